"""The P2 force of a dipped joint on a track support, against Jenkins et al.'s formula (no ROS).

At a dipped joint of total angle 2α the rail's path turns up, and the wheel's vertical velocity
relative to it steps by Δ = 2α·v. The P1 force (hub on the contact spring, a few hundred Hz)
follows at once; then unsprung mass and track move together on the track's spring: the P2
force, at the track mode's frequency. Jenkins et al. (1974), "The effect of track and vehicle
parameters on wheel/rail vertical dynamic forces", Railway Engineering Journal 3(1), 2-16,
give for an unsprung mass M_u on a track of equivalent mass M_t, stiffness K_t and damping C_t

    P2 − P0 = 2α·v·√(M_u/(M_u + M_t))·(1 − π·C_t/(4·√(K_t·(M_u + M_t))))·√(K_t·M_u),

the peak force in the track spring K_t for a rigid contact (the unsprung mass and the track
move as one, M_u + M_t, from the velocity the joint's impulse leaves them with), with the
damping to first order. Two references are computed here for a one-layer track support:

- that formula, with M_u the hub plus half the wheelset (a rigid wheel; the elastic layer
  separates them above its own frequency, and the formula has no place for it);
- the exact response of the two-mass system the formula idealises (M_u on the linear contact
  spring k_H on M_t on K_t, C_t) to the velocity step, by the matrix exponential of its
  4-state equation: the formula without its two approximations (rigid contact, first-order
  damping).

The model runs from rest on a level rail that turns up by 2α at the joint, the kink at the
bottom of a dipped joint's V (a V is three kinks, −α, +2α, −α: with linear contact its response
is the sum of theirs). Its P2 is the largest force in the top layer's spring (K_t times its
compression, static load removed) within one period of the track mode after the kink.

:func:`run_p2_check` runs a rigid wheel over every speed and angle and the elastic wheel over
a range of Ks3; :func:`summary_lines`, :func:`write_force_figure` and
:func:`write_markdown_table` give the printed table, the figure and the markdown tables (the
command ``railvib p2-check``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import scipy.linalg

from railvib_ros.analysis.report import write_markdown
from railvib_ros.errors import ParameterRangeError

from railvib_ros.model.assembly import elements, WHEEL_NAMES
from railvib_ros.model.parameters import SimulationSettings, TrackLayer, VehicleParameters
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m

__all__ = ['FIGURE_WINDOW_S', 'jenkins_p2_increment_n', 'KINK_POSITION_M', 'P2Check',
           'P2Response', 'rigid_wheel_mass_kg', 'run_p2', 'run_p2_check', 'summary_lines',
           'track_mode_period_s', 'two_mass_p2_increment_n', 'write_force_figure',
           'write_markdown_table']

KINK_POSITION_M = 1.0
"""Where the rail turns up, ahead of the front axle at the start (m); the reported wheel
meets it after its axle's distance behind the front axle more."""
FIGURE_WINDOW_S = (-0.005, 0.03)
"""The figure's time around the joint (s)."""


def rigid_wheel_mass_kg(params: VehicleParameters) -> float:
    """The unsprung mass per wheel of a rigid wheel: the hub and half the wheelset (kg)."""
    return params.hub_mass_kg + 0.5 * params.wheelset_mass_kg


def track_mode_period_s(unsprung_mass_kg: float, layer: TrackLayer) -> float:
    """2π·√((M_u + M_t)/K_t): the period of unsprung mass and track moving as one (s)."""
    return 2.0 * math.pi * math.sqrt((unsprung_mass_kg + layer.mass_kg)
                                     / layer.stiffness_n_per_m)


def jenkins_p2_increment_n(unsprung_mass_kg: float, layer: TrackLayer, total_angle_rad: float,
                           speed_m_per_s: float) -> float:
    """P2 − P0 of Jenkins et al. (1974) for the track ``layer`` (N; module docstring)."""
    mass, stiffness = unsprung_mass_kg + layer.mass_kg, layer.stiffness_n_per_m
    damping_factor = 1.0 - math.pi * layer.damping_n_s_per_m / (4.0 * math.sqrt(stiffness * mass))
    return (total_angle_rad * speed_m_per_s * math.sqrt(unsprung_mass_kg / mass)
            * damping_factor * math.sqrt(stiffness * unsprung_mass_kg))


def two_mass_p2_increment_n(unsprung_mass_kg: float, contact_stiffness_n_per_m: float,
                            layer: TrackLayer, total_angle_rad: float,
                            speed_m_per_s: float) -> float:
    """Peak of K_t·(track compression) after a step Δ = 2α·v of the rail's vertical velocity,
    for M_u on the contact spring on the track layer (N; module docstring).

    With u = rail height under the wheel relative to the track mass, the contact force is
    k_H·(u + z_t − z_u); for u = Δ·t the state x = [z_u, z_t, ż_u, ż_t] obeys ẋ = A x + b·Δ·t
    from rest, so x(t) = Δ·∫₀ᵗ e^{A(t−τ)} b τ dτ, taken from one exponential of the augmented
    matrix [[A, b, 0], [0, 0, 1], [0, 0, 0]] (Van Loan 1978) per time on a fine grid.
    """
    m_u, m_t = unsprung_mass_kg, layer.mass_kg
    k_h, k_t, c_t = contact_stiffness_n_per_m, layer.stiffness_n_per_m, layer.damping_n_s_per_m
    system = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                       [-k_h / m_u, k_h / m_u, 0.0, 0.0],
                       [k_h / m_t, -(k_h + k_t) / m_t, 0.0, -c_t / m_t]])
    augmented = np.zeros((6, 6))
    augmented[:4, :4] = system
    augmented[:4, 4] = [0.0, 0.0, k_h / m_u, -k_h / m_t]
    augmented[4, 5] = 1.0
    period_s = track_mode_period_s(m_u, layer)
    step_s = period_s / 4000.0
    propagator = scipy.linalg.expm(augmented * step_s)
    state = np.zeros(6)
    state[5] = 1.0                       # the ramp's unit slope, carried by the last state
    peak = 0.0
    for _ in range(4000):                # one period: the peak comes near a quarter of it
        state = propagator @ state
        peak = max(peak, -k_t * state[1])
    return total_angle_rad * speed_m_per_s * peak


@dataclass(frozen=True)
class P2Response:
    """The forces under one wheel through a joint's kink on a one-layer track support.

    Attributes:
        total_angle_rad: the kink 2α (both rails).
        speed_m_per_s: running speed.
        elastic_layer_stiffness_n_per_m: Ks3 of the run.
        wheel: the reported wheel.
        time_s: (N,) model time; ``joint_time_s`` when the wheel is at the kink.
        track_spring_force_n: (N,) force in the top layer's spring less its static value (N).
        contact_force_n: (N,) wheel-rail contact force (N).
        p2_increment_n: the model's P2 − P0, in the track spring (N).
        jenkins_increment_n: Jenkins et al.'s P2 − P0 with the rigid-wheel mass (N).
        two_mass_increment_n: the exact two-mass P2 − P0 with the rigid-wheel mass (N).
    """

    total_angle_rad: float
    speed_m_per_s: float
    elastic_layer_stiffness_n_per_m: float
    wheel: str
    time_s: np.ndarray
    joint_time_s: float
    track_spring_force_n: np.ndarray
    contact_force_n: np.ndarray
    p2_increment_n: float
    jenkins_increment_n: float
    two_mass_increment_n: float


def run_p2(params: VehicleParameters, settings: SimulationSettings, *, speed_m_per_s: float,
           total_angle_rad: float, sample_rate_hz: float = 10000.0,
           wheel: str = WHEEL_NAMES[0]) -> P2Response:
    """Run the vehicle from rest over a joint's kink on both rails (module docstring), at one
    output step per rail sample, and measure P2 in the top layer of ``params``' support.

    Raises:
        ParameterRangeError: the track support is not one layer (the formula has one).
    """
    support = params.track_support
    if support is None or len(support.layers) != 1:
        raise ParameterRangeError('the P2 formula is for a track of one layer per wheel (e.g. '
                                  'the track support jenkins_1974)')
    layer = support.layers[0]
    column = WHEEL_NAMES.index(wheel)
    trailing = trailing_distances_m(params)
    joint_time_s = (KINK_POSITION_M + float(trailing[column // 2])) / speed_m_per_s
    mass = rigid_wheel_mass_kg(params)
    period_s = track_mode_period_s(mass, layer)
    steps = int(math.ceil((joint_time_s + 1.5 * period_s) * sample_rate_hz))
    front_m = speed_m_per_s / sample_rate_hz * np.arange(1, steps + 1)
    under_wheels_m = front_m[:, None] - np.repeat(trailing, 2)[None, :]
    rail = total_angle_rad * np.maximum(0.0, under_wheels_m - KINK_POSITION_M)
    simulator = VehicleSimulator(params=params, settings=dataclasses.replace(
        settings, output_step_s=1.0 / sample_rate_hz, substeps=1))
    spring = next(e for e in elements(params) if e.name == f'under_{layer.name}_{wheel}')
    times, track_force, contact_force = [], [], []
    for sample in rail:
        result = simulator.push(sample)
        if result is not None:
            times.append(result.time_s)
            contact_force.append(result.contact_force_n[column])
            track_force.append(-spring.stiffness_n_per_m
                               * float(spring.gradient @ simulator.displacement))
    time = np.array(times)
    force = np.array(track_force)
    after = force[(time > joint_time_s) & (time <= joint_time_s + period_s)]
    contact = simulator.matrices.contact.tangent_stiffness_n_per_m
    return P2Response(
        total_angle_rad=total_angle_rad, speed_m_per_s=speed_m_per_s,
        elastic_layer_stiffness_n_per_m=params.elastic_layer_stiffness_n_per_m, wheel=wheel,
        time_s=time, joint_time_s=joint_time_s, track_spring_force_n=force,
        contact_force_n=np.array(contact_force),
        p2_increment_n=float(after.max()),
        jenkins_increment_n=jenkins_p2_increment_n(mass, layer, total_angle_rad,
                                                   speed_m_per_s),
        two_mass_increment_n=two_mass_p2_increment_n(mass, contact, layer, total_angle_rad,
                                                     speed_m_per_s))


@dataclass(frozen=True)
class P2Check:
    """The runs of :func:`run_p2_check`: ``rigid`` per speed and angle (speeds outer),
    ``elastic`` per Ks3 at the middle speed and angle."""

    rigid_ks3_n_per_m: float
    rigid: list[P2Response]
    elastic: list[P2Response]


def run_p2_check(params: VehicleParameters, settings: SimulationSettings, *,
                 speeds_m_per_s: Sequence[float], total_angles_rad: Sequence[float],
                 rigid_ks3_n_per_m: float, ks3_n_per_m: Sequence[float]) -> P2Check:
    """:func:`run_p2` for a rigid wheel (Ks3 ``rigid_ks3_n_per_m``) at every speed and angle,
    and for the elastic wheel at each of ``ks3_n_per_m`` at the middle speed and angle.

    Raises:
        ParameterRangeError: as :func:`run_p2`.
    """
    rigid_params = params.with_elastic_layer(stiffness_n_per_m=rigid_ks3_n_per_m)
    rigid = [run_p2(rigid_params, settings, speed_m_per_s=speed, total_angle_rad=angle)
             for speed in speeds_m_per_s for angle in total_angles_rad]
    elastic = [run_p2(params.with_elastic_layer(stiffness_n_per_m=ks3), settings,
                      speed_m_per_s=speeds_m_per_s[len(speeds_m_per_s) // 2],
                      total_angle_rad=total_angles_rad[len(total_angles_rad) // 2])
               for ks3 in ks3_n_per_m]
    return P2Check(rigid_ks3_n_per_m=rigid_ks3_n_per_m, rigid=rigid, elastic=elastic)


def summary_lines(check: P2Check) -> list[str]:
    """The printed tables: the rigid wheel against the references, then the elastic wheel."""
    lines = [f'{"v m/s":>6s} {"2α mrad":>7s} {"model kN":>9s} {"two-mass kN":>11s} '
             f'{"Jenkins kN":>10s}   (rigid wheel, Ks3 {check.rigid_ks3_n_per_m:g} N/m)']
    lines += [f'{r.speed_m_per_s:6g} {1e3 * r.total_angle_rad:7g} '
              f'{1e-3 * r.p2_increment_n:9.2f} {1e-3 * r.two_mass_increment_n:11.2f} '
              f'{1e-3 * r.jenkins_increment_n:10.2f}' for r in check.rigid]
    lines += [f'Ks3 {r.elastic_layer_stiffness_n_per_m:9.3g} N/m: P2 − P0 '
              f'{1e-3 * r.p2_increment_n:7.2f} kN ({r.p2_increment_n / r.two_mass_increment_n:.3f}'
              ' of the rigid wheel\'s two-mass)' for r in check.elastic]
    return lines


def write_force_figure(responses: Sequence[P2Response], path: Path, title: str) -> Path:
    """Track-spring and contact force against the time from the joint, one pair per run."""
    from railvib_ros.analysis.figures import save_figure   # first: it selects Agg
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for response in responses:
        t = response.time_s - response.joint_time_s
        inside = (t >= FIGURE_WINDOW_S[0]) & (t <= FIGURE_WINDOW_S[1])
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


def write_markdown_table(check: P2Check, path: Path, header: str) -> Path:
    """The markdown tables of the printed figures, under ``header``."""
    lines = [header, '', '### A rigid wheel against the formula', '',
             '| v (m/s) | 2α (mrad) | model P2 − P0 (kN) | two-mass exact (kN) | Jenkins et al. '
             '(kN) | model / two-mass | model / Jenkins |', '|---|---|---|---|---|---|---|']
    for r in check.rigid:
        lines.append(f'| {r.speed_m_per_s:g} | {1e3 * r.total_angle_rad:g} | '
                     f'{1e-3 * r.p2_increment_n:.2f} | {1e-3 * r.two_mass_increment_n:.2f} | '
                     f'{1e-3 * r.jenkins_increment_n:.2f} | '
                     f'{r.p2_increment_n / r.two_mass_increment_n:.3f} | '
                     f'{r.p2_increment_n / r.jenkins_increment_n:.3f} |')
    lines += ['', '### The elastic wheel', '',
              '| Ks3 (N/m) | v (m/s) | 2α (mrad) | model P2 − P0 (kN) | / rigid-wheel two-mass |',
              '|---|---|---|---|---|']
    for r in check.elastic:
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
