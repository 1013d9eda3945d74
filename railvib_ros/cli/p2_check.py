"""``railvib p2-check``: the P2 force of dipped joints on a track support, against Jenkins et al.

Runs the vehicle over the kinks of dipped joints on a one-layer track support (default
``jenkins_1974``, the equivalent track of Jenkins et al.'s formula) and prints, per speed and
joint angle, the model's P2 (the force in the track spring) beside Jenkins et al.'s formula
and the exact two-mass system it idealises, for a rigid wheel (Ks3 = --rigid-ks3); then the
P2 of the elastic wheel over a range of Ks3 at one speed and angle. Writes a markdown table and
a figure of the forces around the joint (railvib_ros.analysis.p2_check). docs/defects/p2.md and
p2.png come from ``p2_check --output-dir docs/defects``.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from railvib_ros.analysis.p2_check import P2Response, run_p2
from railvib_ros.cli.common import (
    add_simulation_arguments, add_vehicle_arguments, positive_float_list, run_cli,
    simulation_from_arguments)
from railvib_ros.analysis.report import write_markdown
from railvib_ros.errors import ConfigError

__all__ = ['main', 'write_figure', 'write_table']

PROG = 'railvib p2-check'
_WINDOW_S = (-0.005, 0.03)   # the figure's time around the joint (s)


def write_figure(responses: Sequence[P2Response], path: Path, title: str) -> Path:
    """Track-spring and contact force against the time from the joint, one pair per run."""
    from railvib_ros.analysis.figures import save_figure   # first: it selects Agg
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for response in responses:
        t = response.time_s - response.joint_time_s
        inside = (t >= _WINDOW_S[0]) & (t <= _WINDOW_S[1])
        label = f'Ks3 {response.elastic_layer_stiffness_n_per_m:.0e} N/m'
        top.plot(1e3 * t[inside], 1e-3 * response.contact_force_n[inside], label=label)
        bottom.plot(1e3 * t[inside], 1e-3 * response.track_spring_force_n[inside], label=label)
    top.set_ylabel(f'contact force {responses[0].wheel} (kN)')
    bottom.set_ylabel('track-spring force less static (kN)')
    bottom.set_xlabel('time from the joint (ms)')
    top.set_title(title)
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    return save_figure(figure, path)


def write_table(rigid: Sequence[P2Response], elastic: Sequence[P2Response], path: Path,
                header: str) -> Path:
    """The markdown tables of the printed figures."""
    lines = [header, '', '### A rigid wheel against the formula', '',
             '| v (m/s) | 2α (mrad) | model P2 − P0 (kN) | two-mass exact (kN) | Jenkins et al. '
             '(kN) | model / two-mass | model / Jenkins |', '|---|---|---|---|---|---|---|']
    for r in rigid:
        lines.append(f'| {r.speed_m_per_s:g} | {1e3 * r.total_angle_rad:g} | '
                     f'{1e-3 * r.p2_increment_n:.2f} | {1e-3 * r.two_mass_increment_n:.2f} | '
                     f'{1e-3 * r.jenkins_increment_n:.2f} | '
                     f'{r.p2_increment_n / r.two_mass_increment_n:.3f} | '
                     f'{r.p2_increment_n / r.jenkins_increment_n:.3f} |')
    lines += ['', '### The elastic wheel', '',
              '| Ks3 (N/m) | v (m/s) | 2α (mrad) | model P2 − P0 (kN) | / rigid-wheel two-mass |',
              '|---|---|---|---|---|']
    for r in elastic:
        lines.append(f'| {r.elastic_layer_stiffness_n_per_m:.3g} | {r.speed_m_per_s:g} | '
                     f'{1e3 * r.total_angle_rad:g} | {1e-3 * r.p2_increment_n:.2f} | '
                     f'{r.p2_increment_n / r.two_mass_increment_n:.3f} |')
    lines += ['', 'A joint\'s kink (the rail turning up by 2α) on both rails, from rest, one '
              'output step per 10 kHz rail sample. P2 − P0: the largest force in the track '
              'spring within a period of the track mode after the kink. Two-mass exact: hub '
              'plus half wheelset on the linear contact spring on the track layer, the exact '
              'response to the velocity step; Jenkins et al. (1974) idealise the contact as '
              'rigid and the damping to first order. Source: railvib_ros.analysis.p2_check.']
    return write_markdown(path, lines)


def _run(arguments: argparse.Namespace) -> int:
    params, settings = simulation_from_arguments(arguments)
    if not arguments.rigid_ks3 > 0:
        raise ConfigError(f'--rigid-ks3 must be > 0 N/m, got {arguments.rigid_ks3:g}')
    rigid_params = params.with_elastic_layer(stiffness_n_per_m=arguments.rigid_ks3)
    try:
        rigid = [run_p2(rigid_params, settings, speed_m_per_s=speed, total_angle_rad=angle)
                 for speed in arguments.speeds for angle in arguments.angles]
        elastic = [run_p2(params.with_elastic_layer(stiffness_n_per_m=ks3), settings,
                          speed_m_per_s=arguments.speeds[len(arguments.speeds) // 2],
                          total_angle_rad=arguments.angles[len(arguments.angles) // 2])
                   for ks3 in arguments.ks3_values]
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    print(f'{"v m/s":>6s} {"2α mrad":>7s} {"model kN":>9s} {"two-mass kN":>11s} '
          f'{"Jenkins kN":>10s}   (rigid wheel, Ks3 {arguments.rigid_ks3:g} N/m)')
    for r in rigid:
        print(f'{r.speed_m_per_s:6g} {1e3 * r.total_angle_rad:7g} '
              f'{1e-3 * r.p2_increment_n:9.2f} {1e-3 * r.two_mass_increment_n:11.2f} '
              f'{1e-3 * r.jenkins_increment_n:10.2f}')
    for r in elastic:
        print(f'Ks3 {r.elastic_layer_stiffness_n_per_m:9.3g} N/m: P2 − P0 '
              f'{1e-3 * r.p2_increment_n:7.2f} kN ({r.p2_increment_n / r.two_mass_increment_n:.3f}'
              ' of the rigid wheel\'s two-mass)')
    what = (f'{arguments.preset or "default preset"} on {arguments.track_support}, '
            f'{settings.contact_model.value} contact')
    out = Path(arguments.output_dir)
    figure = write_figure(elastic, out / 'p2.png', f'P2 at a dipped joint: {what}')
    table = write_table(rigid, elastic, out / 'p2.md',
                        f'Generated by `{PROG}` ({what}); do not edit by hand.')
    print(f'wrote {figure} and {table}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``p2_check``."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--speeds', type=positive_float_list, default=[10.0, 20.0, 30.0],
                        help='running speeds (m/s, comma-separated)')
    parser.add_argument('--angles', type=positive_float_list, default=[0.002, 0.004, 0.006],
                        help='joint total angles 2α (rad, comma-separated)')
    parser.add_argument('--rigid-ks3', type=float, default=1e11,
                        help='Ks3 of the rigid wheel (N/m)')
    parser.add_argument('--ks3-values', type=positive_float_list,
                        default=[1e7, 3e7, 1e8, 3e8, 1e9, 1e10],
                        help='Ks3 of the elastic-wheel runs (N/m, comma-separated)')
    parser.add_argument('--output-dir', default='p2_check_out',
                        help='where the figure and the table go')
    add_vehicle_arguments(parser)
    parser.set_defaults(track_support='jenkins_1974')
    add_simulation_arguments(parser)
    return run_cli(PROG, _run, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
