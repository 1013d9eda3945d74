"""``railvib defect-check``: the paper's model verification, re-run — force through V-shaped
defects.

Runs the vehicle from rest over each track preset (default: the three ``paper_v_defect_*``
presets of config/track.yaml, dipped joints of 2, 4 and 6 mrad on a smooth rail), prints per
preset the force rise at the joint (P1 − P0) beside the single-degree-of-freedom closed form
and Jenkins et al.'s rigid-track P1, and the force fluctuation (max − min)/P0, and writes a
figure of the force around the joint and a markdown table (railvib_ros.analysis.defect_check).
The figures in docs/defects/ come from ``defect_check`` and ``defect_check --scheme hertz``.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from railvib_ros.analysis.defect_check import (
    DefectResponse, ISOLATED_LENGTH_M, run_defect_check)
from railvib_ros.cli.common import (
    add_simulation_arguments, add_vehicle_arguments, name_list, run_cli,
    simulation_from_arguments)
from railvib_ros.analysis.report import write_markdown
from railvib_ros.errors import ConfigError
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.track.presets import load_track_config

__all__ = ['DEFAULT_PRESETS', 'main', 'write_figure', 'write_table']

PROG = 'railvib defect-check'
DEFAULT_PRESETS = ('paper_v_defect_1', 'paper_v_defect_2', 'paper_v_defect_3')
_WINDOW_S = (-0.01, 0.03)   # the figure's time around the joint (s)


def write_figure(responses: Sequence[DefectResponse], path: Path, title: str) -> Path:
    """Force under the wheel against the time from the joint, one curve per preset."""
    from railvib_ros.analysis.figures import save_figure   # first: it selects Agg
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(8, 4.5))
    for response in responses:
        t = response.time_s - response.joint_time_s
        inside = (t >= _WINDOW_S[0]) & (t <= _WINDOW_S[1])
        axis.plot(1e3 * t[inside], 1e-3 * response.force_n[inside],
                  label=f'{response.preset}: 2α = {1e3 * response.joint.total_angle_rad:g} '
                        f'mrad')
    axis.axhline(1e-3 * responses[0].static_load_n, color='grey', lw=0.8, ls=':',
                 label='P0')
    axis.set_xlabel('time from the joint (ms)')
    axis.set_ylabel(f'contact force {responses[0].wheel} (kN)')
    axis.set_title(title)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return save_figure(figure, path)


def write_table(responses: Sequence[DefectResponse], path: Path, header: str) -> Path:
    """The markdown table of the printed figures."""
    lines = [header, '', '| preset | 2α (mrad) | length (m) | depth (mm) | v (m/s) | '
             'P1 − P0 (kN) | (max − min)/P0 | isolated joint: model (kN) | SDOF closed form '
             '(kN) | Jenkins rigid track (kN) |', '|---|---|---|---|---|---|---|---|---|---|']
    for r in responses:
        lines.append(f'| {r.preset} | {1e3 * r.joint.total_angle_rad:g} | {r.joint.length_m:g} '
                     f'| {1e3 * r.joint.depth_m:.3g} | {r.speed_m_per_s:g} | '
                     f'{1e-3 * r.p1_increment_n:.2f} | {r.fluctuation:.3f} | '
                     f'{1e-3 * r.isolated_p1_increment_n:.2f} | '
                     f'{1e-3 * r.sdof_increment_n:.2f} | {1e-3 * r.jenkins_increment_n:.2f} |')
    lines += ['', f'P1 − P0: the force rise at the joint over the force just before it. The '
              f'isolated joint is the same angle over {ISOLATED_LENGTH_M:g} m, where the V\'s '
              'first kink has rung out: the closed forms of railvib_ros.analysis.defect_check '
              'hold there for linear contact (the hub as one degree of freedom; Jenkins et al. '
              '1974, P1 on a rigid track); Hertz contact stiffens as the force rises, and its '
              'P1 comes out above them.']
    return write_markdown(path, lines)


def _run(arguments: argparse.Namespace) -> int:
    params, settings = simulation_from_arguments(arguments)
    if params.track_support is not None:
        raise ConfigError('the closed forms defect_check compares with are for a rigid track; '
                          'for a track support use p2_check')
    track = load_track_config(arguments.track_config)
    presets = [track.preset(name) for name in arguments.track_presets]
    try:
        responses = run_defect_check(params, settings, presets)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    print(f'{"preset":18s} {"2α mrad":>7s} {"P1−P0 kN":>9s} {"(max−min)/P0":>12s} | '
          f'isolated joint: {"model kN":>8s} {"SDOF kN":>8s} {"Jenkins kN":>10s}')
    for r in responses:
        print(f'{r.preset:18s} {1e3 * r.joint.total_angle_rad:7g} '
              f'{1e-3 * r.p1_increment_n:9.2f} {r.fluctuation:12.3f} | {"":16s}'
              f'{1e-3 * r.isolated_p1_increment_n:8.2f} {1e-3 * r.sdof_increment_n:8.2f} '
              f'{1e-3 * r.jenkins_increment_n:10.2f}')
    name = f'v_defects_{arguments.scheme or "default"}'
    vehicle = arguments.preset or load_vehicle_config(arguments.config).default_preset
    what = (f'{vehicle}, Ks3 {params.elastic_layer_stiffness_n_per_m:g} N/m, '
            f'{settings.contact_model.value} contact')
    out = Path(arguments.output_dir)
    figure = write_figure(responses, out / f'{name}.png',
                          f'Dipped joints on a smooth rail: {what}')
    table = write_table(responses, out / f'{name}.md',
                        f'Generated by `{PROG}` ({what}); do not edit by hand.')
    print(f'wrote {figure} and {table}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``defect_check``."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--track-presets', type=name_list, default=list(DEFAULT_PRESETS),
                        help='comma-separated track presets, one dipped joint each')
    parser.add_argument('--track-config', help='track YAML (default: the package\'s own)')
    parser.add_argument('--output-dir', default='defect_check_out',
                        help='where the figure and the table go')
    add_vehicle_arguments(parser)
    add_simulation_arguments(parser)
    return run_cli(PROG, _run, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
