"""The Hertz step through an impact, fed the stream at the sub-step rate (10 kHz input).

The 2 mm cosine dip of :class:`railvib_ros.model.reference.CosineDip` (0.3 m, 80 km/h:
contact lost, re-contact at ~7.6 P0, chatter) under the physical preset, 10 sub-steps a step
each fed its own sample (``impacts:=true``), every step pushed on its own as the real-time
node does.
It prints, per step: the median, 99th percentile and worst wall time of the Hertz step
through the impact (the front axle's 0.2 s) and on the level rail before it, the sub-steps
taken, the same for linear contact on the same input (the ratio of the two in the same
process) and for Hertz fed 1 sample a step (the default stream); the largest contact-force
error of both Hertz runs against scipy's Radau on the continuous dip (no samples:
:func:`railvib_ros.model.reference.hertz_reference` with ``rail_m``), in % of P0; and the
steps the 1-sample run flags ``under_sampled``. ``--repeats`` runs take the fastest of each
step (these machines are noisy; the worst step of the fastest runs is the step's own cost).

Usage: ``.venv/bin/python benchmarks/bench_impact.py [--repeats 3]``. Results:
docs/benchmarks.md, "Impacts at 10 kHz input".
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from railvib_ros.model.follower import TrackFollower
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.reference import CosineDip, dip_wheel_samples, hertz_reference
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.threads import limit_blas_threads

STEPS = 200          # the front axle's dip, impact and chatter
LEVEL_STEPS = 8      # before the dip (0.2 m ahead: 9 ms)
limit_blas_threads()  # as the node runs the model


def timed_run(settings, params, wheels: np.ndarray, per_step: int
              ) -> tuple[np.ndarray, np.ndarray, VehicleSimulator]:
    """Wall time of every step pushed on its own (s), the contact forces (steps, 8), and the
    simulator; ``wheels``: (steps·per_step + 1, 8) samples, row 0 the start."""
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    simulator.start_on_rail(wheels[0])
    times, forces = [], []
    for sample in wheels[1:].reshape(-1, per_step, wheels.shape[1]):
        started = time.perf_counter()
        result = simulator.push(sample if per_step > 1 else sample[0])
        times.append(time.perf_counter() - started)
        if result is not None:
            forces.append(result.contact_force_n.copy())
    return np.array(times), np.array(forces), simulator


def flagged_steps(config, params, dip: CosineDip) -> int:
    """Steps the follower flags ``under_sampled`` on the dip fed 1 sample a step."""
    simulator = VehicleSimulator(params=params, settings=config.settings(scheme='hertz'))
    follower = TrackFollower(simulator, trailing_distances_m(params))
    steps = follower.push_steps(dip.front_axle_rows(STEPS).tolist()) + follower.finish_segment()
    return sum(step.under_sampled for step in steps)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3, help='runs per case (default 3)')
    args = parser.parse_args()
    config = load_vehicle_config()
    params = config.preset('physical')
    dip = CosineDip(2e-3)
    cases = {'hertz': (config.settings(scheme='hertz', substeps=10), 10),
             'linear': (config.settings(substeps=10), 10),
             'hertz, 1 kHz input': (config.settings(scheme='hertz'), 1)}
    rail = kernel(config.simulation.rail_reconstruction)
    best: dict[str, np.ndarray] = {}
    forces: dict[str, np.ndarray] = {}
    substeps: dict[str, int] = {}
    for name, (settings, per_step) in cases.items():
        wheels = dip_wheel_samples(params, rail, dip.depth_m, STEPS * per_step,
                                   step_s=settings.output_step_s / per_step)
        for _ in range(args.repeats):
            times, forces[name], simulator = timed_run(settings, params, wheels, per_step)
            best[name] = np.minimum(best.get(name, times), times)
            substeps[name] = simulator.substeps_taken
    matrices = simulator.matrices
    _, truth = hertz_reference(matrices, rail, wheels, config.simulation.output_step_s,
                               rail_m=dip.wheel_heights_m(params))
    static_n = matrices.contact.static_load_n
    compared = slice(0, STEPS - 10)
    impact = slice(LEVEL_STEPS, STEPS)
    print(f'{"per step (µs)":42s} {"median":>8s} {"p99":>8s} {"worst":>8s} '
          f'{"sub-steps a step (run)":>22s}')
    for name, (_, per_step) in cases.items():
        # the level rail before the dip at 10 kHz (at 1 kHz those pushes wait for look-ahead)
        parts = [(impact, 'through the dip')] + (
            [(slice(1, LEVEL_STEPS), 'level rail')] if per_step > 1 else [])
        for part, label in parts:
            values = best[name][part] * 1e6
            count = f'{substeps[name] / STEPS:.0f}' if part is impact else ''  # whole run
            print(f'{f"{name}, {label}":42s} {np.median(values):8.0f} '
                  f'{np.percentile(values, 99):8.0f} {values.max():8.0f} {count:>22s}')
    ratio = np.median(best['hertz'][impact]) / np.median(best['linear'][impact])
    print(f'Hertz / linear at 10 kHz through the dip (median): {ratio:.1f}x; worst Hertz step '
          f'{best["hertz"][impact].max() * 1e3:.2f} ms')
    for name in ('hertz', 'hertz, 1 kHz input'):
        error_p0 = np.abs(forces[name][compared] - truth[compared]).max() / static_n
        print(f'{name}: largest contact-force error against Radau on the continuous dip '
              f'{100 * error_p0:.2f} % of P0 (peak {truth.max() / static_n:.2f} P0)')
    print(f'1 kHz input: {flagged_steps(config, params, dip)} of {STEPS} steps flagged '
          'under_sampled')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
