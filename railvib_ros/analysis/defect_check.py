"""The dipped-joint check: wheel-rail force through a "V-shaped" rail defect (no ROS).

The paper verifies its model by running three V-shaped defects and finding that the force
fluctuation grows with the defect (its section 2.4, Figure 5; no values given). Here each
defect is a :class:`~railvib_ros.track.defects.DippedJoint` of total angle 2α on a smooth rail
(the ``paper_v_defect_*`` presets of ``config/track.yaml``), run at the rail's own sample rate
(one output step per sample, so the ~370 Hz hub-on-contact transient is resolved), and the
force under the reported wheel is judged against two closed forms of the continuous problem:

- the hub as a single degree of freedom at the joint (valid for the first half period, during
  which the wheelset barely moves): mass m_hub on the contact spring k_H to the rail and the
  elastic layer (Ks3, Cs3) to the wheelset, taken as moving on at the rail's speed before the
  joint. The rail's vertical velocity steps by Δ = 2α·v at the joint; the contact force rises
  by F(t) = k_H·(Δ·t − x(t)) with m·ẍ + Cs3·ẋ + (k_H + Ks3)·x = k_H·Δ·t, x(0) = ẋ(0) = 0,
  whose closed form is the ramp response of a damped oscillator (Rao, "Mechanical
  Vibrations", 6th ed., 2017, sec. 4.5: x_p = (k_H·Δ/K)·(t − Cs3/K) plus the free
  oscillation that starts it at rest);
- the P1 force of Jenkins et al. (1974) on a rigid track (their effective track mass → ∞),
  P1 − P0 = 2α·v·√(k_H·m_u) with m_u the hub: the undamped limit of the above for Ks3 ≪ k_H.

:func:`summary_lines`, :func:`write_force_figure` and :func:`write_markdown_table` give the
printed table, the figure of the force around the joint and the markdown table (the command
``railvib defect-check``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from railvib_ros.analysis.report import write_markdown
from railvib_ros.errors import ConfigError

from railvib_ros.model.assembly import assemble, WHEEL_NAMES
from railvib_ros.model.batch import axle_rail_inputs
from railvib_ros.model.parameters import SimulationSettings, VehicleParameters
from railvib_ros.model.outputs import RunResult
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.defects import DippedJoint
from railvib_ros.track.presets import TrackPreset
from railvib_ros.track.synthesis import RailProfileSynthesizer

__all__ = ['AFTER_JOINT_S', 'DefectResponse', 'FIGURE_WINDOW_S', 'ISOLATED_LENGTH_M',
           'jenkins_rigid_p1_increment_n', 'run_defect_check', 'sdof_p1_increment_n',
           'sdof_ramp_force_n', 'summary_lines', 'write_force_figure', 'write_markdown_table']

AFTER_JOINT_S = 0.3
"""Simulated time after the reported wheel passed the joint (s)."""
ISOLATED_LENGTH_M = 8.0
"""Length of the joint the closed forms are checked on (m): the hub-on-contact mode (damping
ratio ~1.5 % with the presets' Cs3) rings out between the V's first kink and the joint."""
FIGURE_WINDOW_S = (-0.01, 0.03)
"""The figure's time around the joint (s)."""


@dataclass(frozen=True)
class DefectResponse:
    """The force under one wheel through a dipped joint, and the closed forms' P1.

    Attributes:
        preset: the track preset.
        joint: the defect.
        speed_m_per_s: running speed.
        wheel: the reported wheel.
        time_s: (N,) model time (s); ``joint_time_s`` when the wheel is at the joint.
        force_n: (N,) contact force under the wheel (N).
        static_load_n: P0 (N).
        p1_increment_n: largest force rise over the force just before the joint, within a
            period of the hub-on-contact mode after it (N).
        fluctuation: (max − min)/P0 of the force over the run.
        isolated_p1_increment_n: p1_increment_n of the same joint stretched to
            ISOLATED_LENGTH_M, where the V's first kink has rung out before the joint (N).
        sdof_increment_n: the single-degree-of-freedom closed form of that (N).
        jenkins_increment_n: 2α·v·√(k_H·m_hub) (N).
    """

    preset: str
    joint: DippedJoint
    speed_m_per_s: float
    wheel: str
    time_s: np.ndarray
    force_n: np.ndarray
    joint_time_s: float
    static_load_n: float
    p1_increment_n: float
    fluctuation: float
    isolated_p1_increment_n: float
    sdof_increment_n: float
    jenkins_increment_n: float


def _hub_terms(params: VehicleParameters, tangent_n_per_m: float) -> tuple[float, float,
                                                                           float, float]:
    """(k_H, K = k_H + Ks3, Cs3, m_hub) of the hub's oscillation on the contact."""
    return (tangent_n_per_m, tangent_n_per_m + params.elastic_layer_stiffness_n_per_m,
            params.elastic_layer_damping_n_s_per_m, params.hub_mass_kg)


def sdof_ramp_force_n(params: VehicleParameters, tangent_n_per_m: float,
                      t_s: np.ndarray) -> np.ndarray:
    """F(t) = k_H·(t − x(t)) of a unit step (1 m/s) of the rail's velocity at t = 0: the
    closed form of the module docstring, 0 before the step (N per m/s)."""
    k_h, stiffness, damping, mass = _hub_terms(params, tangent_n_per_m)
    omega = math.sqrt(stiffness / mass)
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    omega_d = omega * math.sqrt(1.0 - zeta ** 2)
    gain = k_h / stiffness
    a = gain * damping / stiffness
    b = (zeta * omega * a - gain) / omega_d
    t = np.maximum(np.asarray(t_s, dtype=float), 0.0)
    x = (gain * (t - damping / stiffness)
         + np.exp(-zeta * omega * t) * (a * np.cos(omega_d * t) + b * np.sin(omega_d * t)))
    return k_h * (t - x)


def sdof_p1_increment_n(params: VehicleParameters, tangent_n_per_m: float,
                        joint: DippedJoint, speed_m_per_s: float) -> float:
    """P1 − (force just before the joint) of the hub as one degree of freedom, for the
    joint's velocity step 2α·v alone: the peak within a period (N). It holds where the V's
    first kink has rung out (a long dip: ISOLATED_LENGTH_M)."""
    _, stiffness, _, mass = _hub_terms(params, tangent_n_per_m)
    t = np.linspace(0.0, 2.0 * math.pi / math.sqrt(stiffness / mass), 20001)
    step = joint.total_angle_rad * speed_m_per_s
    return float(np.max(step * sdof_ramp_force_n(params, tangent_n_per_m, t)))


def jenkins_rigid_p1_increment_n(params: VehicleParameters, tangent_n_per_m: float,
                                 joint: DippedJoint, speed_m_per_s: float) -> float:
    """Jenkins et al.'s P1 − P0 on a rigid track, 2α·v·√(k_H·m_hub) (N)."""
    return joint.total_angle_rad * speed_m_per_s * math.sqrt(tangent_n_per_m
                                                             * params.hub_mass_kg)


def _through_joint(params: VehicleParameters, settings: SimulationSettings,
                   preset: TrackPreset, column: int) -> tuple[RunResult, float, float, float]:
    """Run ``preset`` (its one joint) from rest: (result, joint time, P1 rise, P0)."""
    (joint,) = preset.defects
    trailing = trailing_distances_m(params)
    joint_time_s = (joint.position_m + float(trailing[column // 2])) / preset.speed_m_per_s
    steps = int(math.ceil((joint_time_s + AFTER_JOINT_S) * preset.sample_rate_hz))
    rail = axle_rail_inputs(RailProfileSynthesizer.from_preset(preset), trailing_m=trailing,
                            step_count=steps, substeps=1, sample_step_m=preset.step_m)
    simulator = VehicleSimulator(params=params, settings=dataclasses.replace(
        settings, output_step_s=1.0 / preset.sample_rate_hz, substeps=1))
    simulator.start_on_rail(rail[0, 0])
    result = simulator.run(rail)
    force = result.contact_force_n[:, column]
    _, stiffness, _, mass = _hub_terms(
        params, simulator.matrices.contact.tangent_stiffness_n_per_m)
    period_s = 2.0 * math.pi / math.sqrt(stiffness / mass)
    before = int(np.searchsorted(result.time_s, joint_time_s)) - 1
    after = force[before + 1:][result.time_s[before + 1:] <= joint_time_s + period_s]
    return (result, joint_time_s, float(after.max() - force[before]),
            simulator.matrices.contact.static_load_n)


def run_defect_check(params: VehicleParameters, settings: SimulationSettings,
                     presets: Sequence[TrackPreset], *,
                     wheel: str = WHEEL_NAMES[0]) -> list[DefectResponse]:
    """Run each preset (one :class:`DippedJoint` on a rail) with the vehicle from rest, and
    the same joint stretched to :data:`ISOLATED_LENGTH_M` for the closed forms.

    The output step is the preset's sample interval (one rail sample per step); the contact
    model, integrator and rail reconstruction are ``settings``'.

    Raises:
        ConfigError: a preset with anything but one dipped joint.
    """
    responses = []
    column = WHEEL_NAMES.index(wheel)
    tangent = assemble(params).contact.tangent_stiffness_n_per_m
    for preset in presets:
        if len(preset.defects) != 1 or not isinstance(preset.defects[0], DippedJoint):
            raise ConfigError(f'preset {preset.name}: needs exactly one dipped joint, '
                              f'has {len(preset.defects)} defect(s)')
        joint = preset.defects[0]
        result, joint_time_s, rise, static = _through_joint(params, settings, preset, column)
        isolated = dataclasses.replace(preset, defects=(dataclasses.replace(
            joint, length_m=ISOLATED_LENGTH_M,
            position_m=max(joint.position_m, ISOLATED_LENGTH_M)),))
        force = result.contact_force_n[:, column]
        responses.append(DefectResponse(
            preset=preset.name, joint=joint, speed_m_per_s=preset.speed_m_per_s, wheel=wheel,
            time_s=result.time_s, force_n=force, joint_time_s=joint_time_s,
            static_load_n=static, p1_increment_n=rise,
            fluctuation=float((force.max() - force.min()) / static),
            isolated_p1_increment_n=_through_joint(params, settings, isolated, column)[2],
            sdof_increment_n=sdof_p1_increment_n(params, tangent, joint,
                                                 preset.speed_m_per_s),
            jenkins_increment_n=jenkins_rigid_p1_increment_n(params, tangent, joint,
                                                             preset.speed_m_per_s)))
    return responses


def summary_lines(responses: Sequence[DefectResponse]) -> list[str]:
    """The printed table: per preset the force rise, the fluctuation and the closed forms."""
    lines = [f'{"preset":18s} {"2α mrad":>7s} {"P1−P0 kN":>9s} {"(max−min)/P0":>12s} | '
             f'isolated joint: {"model kN":>8s} {"SDOF kN":>8s} {"Jenkins kN":>10s}']
    lines += [f'{r.preset:18s} {1e3 * r.joint.total_angle_rad:7g} '
              f'{1e-3 * r.p1_increment_n:9.2f} {r.fluctuation:12.3f} | {"":16s}'
              f'{1e-3 * r.isolated_p1_increment_n:8.2f} {1e-3 * r.sdof_increment_n:8.2f} '
              f'{1e-3 * r.jenkins_increment_n:10.2f}' for r in responses]
    return lines


def write_force_figure(responses: Sequence[DefectResponse], path: Path, title: str) -> Path:
    """Force under the wheel against the time from the joint, one curve per preset."""
    from railvib_ros.analysis.figures import save_figure   # first: it selects Agg
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(8, 4.5))
    for response in responses:
        t = response.time_s - response.joint_time_s
        inside = (t >= FIGURE_WINDOW_S[0]) & (t <= FIGURE_WINDOW_S[1])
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


def write_markdown_table(responses: Sequence[DefectResponse], path: Path, header: str) -> Path:
    """The markdown table of the printed figures, under ``header``."""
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
