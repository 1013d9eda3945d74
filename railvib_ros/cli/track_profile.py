"""``railvib track-profile``: write a synthesised rail profile (CSV) and its PSD plot (PNG),
no ROS.

Example::

    track_profile --preset paper_condition_1 --duration-s 10 --csv p1.csv --png p1.png

The CSV has the columns ``sample,position_m,time_s,left_rail_m,right_rail_m``. The PNG shows
the profiles and the left rail's Welch PSD over the target spectrum (log-log, band shaded).
A bad preset, file or value prints one line ``track_profile: error: ...`` and returns 2.
"""
from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np

from railvib_ros.cli.common import fill_defaults
from railvib_ros.config import Field, finite_positive, positive
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

__all__ = ['build_parser', 'COMMAND', 'main', 'MAX_SAMPLES', 'PROG', 'run']

COMMAND = 'track-profile'
PROG = f'railvib {COMMAND}'
MAX_SAMPLES = 50_000_000


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = argparse.ArgumentParser(
        prog=PROG, description='Synthesise a left/right rail irregularity profile from a '
                               'config/track.yaml preset; write CSV and a PSD plot.')
    parser.add_argument('--preset', help='preset name (default: the file\'s default_preset)')
    parser.add_argument('--config', type=Path, help='track.yaml to use (default: the package\'s)')
    parser.add_argument('--duration-s', type=float,
                        help='length of the profile in seconds of running (default: '
                             'config/commands.yaml\'s)')
    parser.add_argument('--start-m', type=float, default=0.0,
                        help='track position of the first sample and of the fade-in (m)')
    parser.add_argument('--seed', type=int, help='override the preset\'s seed')
    parser.add_argument('--components', type=int, help='override the preset\'s component count')
    parser.add_argument('--csv', type=Path, default=Path('track_profile.csv'),
                        help='CSV output (default track_profile.csv)')
    parser.add_argument('--png', type=Path, default=Path('track_profile.png'),
                        help='PNG output (default track_profile.png)')
    return parser


def _write_csv(path: Path, positions_m: np.ndarray, left_m: np.ndarray, right_m: np.ndarray,
               speed_m_per_s: float, start_m: float) -> None:
    """Write the profile as CSV with a header line."""
    index = np.arange(positions_m.size)
    table = np.column_stack([index, positions_m, (positions_m - start_m) / speed_m_per_s,
                             left_m + 0.0, right_m + 0.0])  # + 0.0: no '-0'
    np.savetxt(path, table, delimiter=',', fmt=['%d', '%.9f', '%.9f', '%.9e', '%.9e'],
               header='sample,position_m,time_s,left_rail_m,right_rail_m', comments='')


def run(args: argparse.Namespace) -> None:
    """Synthesise and write the files.

    Raises:
        ConfigError, ParameterRangeError: bad preset or value. OSError: files not writable.
    """
    from railvib_ros.track.plot import plot_profile_psd

    fill_defaults(args, COMMAND, {'duration_s': Field(float, positive)})
    preset = load_track_config(args.config).preset(args.preset)
    finite_positive('--duration-s', args.duration_s)
    if not math.isfinite(args.start_m):
        raise ParameterRangeError(f'--start-m must be finite (got {args.start_m})')
    count = int(round(args.duration_s * preset.sample_rate_hz))
    if not 16 <= count <= MAX_SAMPLES:
        raise ParameterRangeError(f'--duration-s gives {count} samples at '
                                  f'{preset.sample_rate_hz:g} Hz; use 16 to {MAX_SAMPLES}')
    synthesizer = RailProfileSynthesizer.from_preset(
        preset, seed=args.seed, component_count=args.components, fade_in_start_m=args.start_m)
    positions, left, right = synthesizer.evaluate_uniform(args.start_m, count, preset.step_m)
    _write_csv(args.csv, positions, left, right, preset.speed_m_per_s, args.start_m)
    plot_profile_psd(args.png, synthesizer, positions, left, right,
                     speed_m_per_s=preset.speed_m_per_s, sample_rate_hz=preset.sample_rate_hz,
                     title=f'{preset.name}: {preset.description}')
    print(f'{PROG}: {preset.name}: {count} samples, rail RMS {1e3 * synthesizer.rail_rms_m:.4g} '
          f'mm (expected), realised {1e3 * float(np.std(left)):.4g} mm; wrote {args.csv} and '
          f'{args.png}')


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``track_profile``; returns the exit status (0 ok, 2 bad input)."""
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            run(args)
            status = 0
        except (ConfigError, ParameterRangeError) as exc:
            print(f'{PROG}: error: {exc}', file=sys.stderr)
            status = 2
        except OSError as exc:
            print(f'{PROG}: error: {exc.filename or ""}: {exc.strerror or exc}', file=sys.stderr)
            status = 2
    for warning in caught:
        print(f'{PROG}: warning: {warning.message}', file=sys.stderr)
    return status


if __name__ == '__main__':
    sys.exit(main())
