"""Accuracy and cost of each integration setting against the physical truth.

For each setting (the defaults, the paper's scheme, the exact propagator on a linearly held
rail, Newmark with 10 sub-steps on the smooth rail, nonlinear Hertz) and each input rate
(1 kHz, 10 kHz) it prints:

- the RMS error of the hub accelerations and of the contact-force fluctuations against the
  steady-state harmonic response of the linear model to a smooth multi-sine rail (both rails,
  8 wheels, axle delays; ``railvib_ros.model.reference``), for rail content up to 0.1 × and
  at 0.15-0.25 × the input rate;
- the hub-mode frequency error: the free ringing after a smooth dip (matrix pencil on the
  1 kHz output) against the continuous system's eigenvalues;
- the cost of one 1 ms step (µs, 5 s of input, this process);
- nonlinear Hertz through loss of contact and impact: a 2 mm and a 0.4 mm cosine dip against
  scipy's Radau on the same nonlinear ODE (max contact-force error in % of P0, RMS hub
  acceleration error, contact-loss steps), and the cost per step there and on the graph's
  default track (FRA class 5);
- a 10 s run on the default track (linear contact: the defaults at 1 kHz input, and Newmark
  with 10 sub-steps at 10 kHz input) computed as a whole (``VehicleSimulator.run``, the modal
  filter bank of ``railvib_ros.model.filterbank``; the bank's construction is part of the
  first run and shown apart) against the same run stepped (every step pushed) and a bare
  numpy loop of the step's matrix product, with the largest differences of the hub
  accelerations and contact forces between whole and stepped;
- the same default 10 s run with the process's BLAS at its default (one thread per core, as
  in a user's program that imports the core) and at one thread: ``VehicleSimulator.run`` takes
  one thread itself, so the two cost the same; the run without that limit (its inner path) at
  the default threads is what a user paid before.

Run with ``.venv/bin/python benchmarks/bench_model.py``.
"""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from railvib_ros.model.assembly import DOF_COUNT
from railvib_ros.model.batch import axle_rail_inputs
from railvib_ros.model.parameters import Integrator
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import Reconstruction
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.compiled import linear_filter_bank
from railvib_ros.model.reference import (
    dip_wheel_samples, errors_against, hertz_reference, hub_ringing_frequencies_hz,
    run_step_by_step,
    smooth_rail_errors)
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m, wheel_inputs_from_samples
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer
from railvib_ros.threads import limit_blas_threads

BAND_LOW = (1.0, 3.0, 7.0, 13.0, 25.0, 60.0, 100.0)   # × rate / 1 kHz: up to 0.1 × rate
BAND_HIGH = (150.0, 250.0)                            # 0.15-0.25 × rate
STATE_SIZE = 3 * DOF_COUNT                            # [q, q̇, q̈]

limit_blas_threads()  # as the nodes and the commands run the model (blas_threads undoes it)


def hub_mode_error(params, settings) -> float:
    """Relative error of the hub ringing frequency seen in the 1 kHz output."""
    estimated, true_hz = hub_ringing_frequencies_hz(params, settings)
    return estimated / true_hz - 1.0


def cost_per_step_us(params, settings, per_step: int) -> float:
    """Wall time of one output step (µs) over 5 s of smooth rail, pushed sample by sample."""
    steps = 5000
    times = np.arange(steps * per_step) / (1000.0 * per_step)
    rail = 1e-4 * np.sin(2 * np.pi * 7.0 * times)[:, None] * np.linspace(0.5, 1.0, 8)
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    push = simulator.push
    samples = list(rail.reshape(steps, per_step, 8))
    started = time.perf_counter()
    for sample in samples:   # what the node does per step
        push(sample)
    return (time.perf_counter() - started) / steps * 1e6


def main() -> None:
    config = load_vehicle_config()
    params = config.preset('physical')
    base = config.simulation
    settings = {
        'default (exact, quintic spline)': base,
        'paper (Newmark 1 ms, linear hold)': config.scheme('paper'),
        'exact, linear hold': dataclasses.replace(
            base, rail_reconstruction=Reconstruction.LINEAR),
        'Newmark 10 sub-steps, quintic': dataclasses.replace(
            base, integrator=Integrator.NEWMARK, substeps=10),
    }
    print(f'{"setting":36s} {"rate":>6s} {"accel ≤0.1fs":>12s} {"force ≤0.1fs":>12s} '
          f'{"accel .15-.25":>13s} {"force .15-.25":>13s} {"hub mode":>9s} {"µs/step":>8s}')
    # Hertz against the linear truth at an amplitude where the Hertz curve is its tangent to
    # ~1e-4 (0.1 µm: Δδ/(4δ0) with δ0 = 75 µm): what is left is the scheme's own error
    settings['hertz scheme, 0.1 µm rail'] = config.scheme('hertz')
    for name, setting in settings.items():
        mode = hub_mode_error(params, setting)
        amplitude = 1e-7 if setting.contact_model.value == 'hertz' else 1e-4
        for rate in (1000.0, 10000.0):
            per_step = int(round(rate / 1000.0))
            current = dataclasses.replace(setting, substeps=max(setting.substeps, per_step))
            scale = rate / 1000.0
            low = smooth_rail_errors(params, current, rate, scale * np.array(BAND_LOW),
                                     amplitude_m=amplitude)
            high = smooth_rail_errors(params, current, rate, scale * np.array(BAND_HIGH),
                                      amplitude_m=amplitude)
            cost = cost_per_step_us(params, current, per_step)
            print(f'{name:36s} {rate / 1000:4.0f}k {100 * low[0]:11.4f}% {100 * low[1]:11.4f}% '
                  f'{100 * high[0]:12.3f}% {100 * high[1]:12.3f}% {100 * mode:8.2f}% '
                  f'{cost:8.1f}')
    hertz_cases(params, config.scheme('hertz'))
    whole_runs(params, base)
    blas_threads(params, base)


def hertz_cases(params, settings) -> None:
    """Hertz against Radau on two dips, and its cost on the default track."""
    reconstruction = kernel(settings.rail_reconstruction)
    print(f'\n{"Hertz case":28s} {"force err (P0)":>14s} {"accel RMS err":>13s} '
          f'{"lost steps ours/Radau":>22s} {"µs/step":>8s} {"sub-steps/step":>14s}')
    steps = 250
    for depth in (2e-3, 0.4e-3):
        wheels = dip_wheel_samples(params, reconstruction, depth, steps)
        simulator = VehicleSimulator(params=params, settings=settings)
        simulator.start_on_rail(wheels[0])
        started = time.perf_counter()
        result = simulator.run(wheels[1:])
        cost = (time.perf_counter() - started) / steps * 1e6
        accel, force = hertz_reference(simulator.matrices, reconstruction, wheels,
                                       settings.output_step_s)
        part = slice(0, steps - 10)
        static = simulator.matrices.contact.static_load_n
        force_error, accel_error = errors_against(result, accel, force, compared=part,
                                                  static_load_n=static)
        lost = f'{int(result.contact_lost[part].sum())}/{int((force[part] <= 0).sum())}'
        print(f'{f"{depth * 1e3:g} mm dip, 0.3 m":28s} {100 * force_error:13.3f}% '
              f'{100 * accel_error:12.3f}% {lost:>22s} {cost:8.0f} '
              f'{simulator.substeps_taken / steps:14.1f}')
    track = load_track_config().preset()
    _, positions, left, right = RailProfileSynthesizer.from_preset(track).stream(
        start_m=0.0).next_chunk(5000)
    wheels = wheel_inputs_from_samples(params, positions, left, right, kernel=reconstruction)
    simulator = VehicleSimulator(params=params, settings=settings)
    simulator.start_on_rail(wheels[0])
    started = time.perf_counter()
    simulator.run(wheels)
    cost = (time.perf_counter() - started) / len(wheels) * 1e6
    print(f'{track.name + " (default track)":28s} {"":>14s} {"":>13s} {"":>22s} {cost:8.0f} '
          f'{simulator.substeps_taken / len(wheels):14.1f}')


def whole_runs(params, base) -> None:
    """A 10 s linear run as a whole, stepped, and as a bare numpy loop of the same products."""
    track = load_track_config().preset()
    synthesizer = RailProfileSynthesizer.from_preset(track)
    print(f'\n{"10 s run, linear contact":34s} {"whole (ms)":>10s} {"of it bank":>10s} '
          f'{"stepped (ms)":>12s} {"numpy loop":>10s} {"max |Δa| m/s²":>13s} '
          f'{"max |ΔP| N":>10s}')
    cases = {'default (exact, 1 kHz input)': (base, 1),
             'Newmark 10 sub-steps, 10 kHz input': (
                 dataclasses.replace(base, integrator=Integrator.NEWMARK, substeps=10), 10)}
    for name, (settings, per_step) in cases.items():
        rail = axle_rail_inputs(synthesizer, trailing_m=trailing_distances_m(params),
                                step_count=10000, substeps=per_step,
                                sample_step_m=track.step_m / per_step)

        def make(settings=settings, per_step=per_step, rail=rail):
            simulator = VehicleSimulator(params=params, settings=settings,
                                         input_samples_per_step=per_step)
            simulator.start_on_rail(rail.reshape(-1, 8)[0])
            return simulator

        whole_ms = _best_ms(lambda simulator: simulator.run(rail), make, 7)
        matrix = make().compile(params).output_matrix
        bank_ms = _best_ms(lambda _: linear_filter_bank(matrix, per_step), make, 7)
        stepped_ms = _best_ms(lambda simulator: run_step_by_step(simulator, rail), make, 3)
        whole, stepped = make(), make()
        first, second = whole.run(rail), run_step_by_step(stepped, rail)
        accel = np.abs(first.hub_acceleration_m_per_s2 - second.hub_acceleration_m_per_s2).max()
        force = np.abs(first.contact_force_n - second.contact_force_n).max()
        windows = _windows(matrix, rail, per_step)
        loop_ms = _best_ms(lambda _: _numpy_loop(matrix, windows), make, 3)
        print(f'{name:34s} {whole_ms:10.1f} {bank_ms:10.1f} {stepped_ms:12.1f} '
              f'{loop_ms:10.1f} {accel:13.1e} {force:10.1e}')


def blas_threads(params, base) -> None:
    """The default 10 s whole run at the default BLAS threads and at one, µs per step."""
    import threadpoolctl

    track = load_track_config().preset()
    rail = axle_rail_inputs(RailProfileSynthesizer.from_preset(track),
                            trailing_m=trailing_distances_m(params), step_count=10000,
                            substeps=1, sample_step_m=track.step_m)

    def make():
        simulator = VehicleSimulator(params=params, settings=base)
        simulator.start_on_rail(rail.reshape(-1, 8)[0])
        return simulator

    def unlimited(simulator):  # the whole-run path without run()'s own BLAS limit
        simulator._run(rail, flush=True)

    threads = os.cpu_count() or 1
    cases = {}
    with threadpoolctl.threadpool_limits(limits=threads, user_api='blas'):
        cases[f'run(), BLAS default ({threads} threads)'] = _best_ms(
            lambda simulator: simulator.run(rail), make, 7)
        cases[f'inner path, BLAS default ({threads} threads)'] = _best_ms(unlimited, make, 7)
    with threadpoolctl.threadpool_limits(limits=1, user_api='blas'):
        cases['run(), BLAS 1 thread'] = _best_ms(lambda simulator: simulator.run(rail), make, 7)
    reference = cases['run(), BLAS 1 thread']
    print(f'\n{"10 s default run, BLAS threads":44s} {"µs/step":>8s} {"vs 1 thread":>11s}')
    for name, milliseconds in cases.items():
        print(f'{name:44s} {1e3 * milliseconds / len(rail):8.2f} '
              f'{milliseconds / reference:10.2f}x')


def _best_ms(run, make, repeats: int) -> float:
    """Fastest of ``repeats`` calls of run(make()) (ms), make() not timed."""
    times = []
    for _ in range(repeats):
        subject = make()
        started = time.perf_counter()
        run(subject)
        times.append(time.perf_counter() - started)
    return 1e3 * min(times)


def _windows(matrix, rail, per_step) -> np.ndarray:
    """The run's step windows (steps, window·8), the level rail before the first sample."""
    window = (matrix.shape[1] - STATE_SIZE) // 8
    samples = rail.reshape(-1, 8)
    samples = np.vstack([np.repeat(samples[:1], window, axis=0), samples])
    views = np.lib.stride_tricks.sliding_window_view(samples, (window, 8))[::per_step, 0]
    return views[:len(rail)].reshape(len(rail), -1).copy()


def _numpy_loop(matrix, windows) -> None:
    """The step's product [T | W; outputs]·[X, window] per step, nothing else in the loop."""
    operand = np.zeros(matrix.shape[1])
    state = operand[:STATE_SIZE]
    for window in windows:
        operand[STATE_SIZE:] = window
        operand[:STATE_SIZE] = state
        state = (matrix @ operand)[:STATE_SIZE]


if __name__ == '__main__':
    main()
