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
- the cost of one 1 ms step (µs, 5 s of input, this process).

Run with ``.venv/bin/python benchmarks/bench_model.py``.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from railvib_ros.model.parameters import Integrator
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import Reconstruction
from railvib_ros.model.reference import ringing_frequencies_hz, smooth_rail_errors
from railvib_ros.model.simulator import VehicleSimulator

BAND_LOW = (1.0, 3.0, 7.0, 13.0, 25.0, 60.0, 100.0)   # × rate / 1 kHz: up to 0.1 × rate
BAND_HIGH = (150.0, 250.0)                            # 0.15-0.25 × rate


def hub_mode_error(params, settings) -> float:
    """Relative error of the hub ringing frequency seen in the 1 kHz output."""
    samples = np.zeros((400, 8))
    samples[100:121, 0] = -5e-6 * (1 - np.cos(2 * np.pi * np.arange(21) / 20))
    simulator = VehicleSimulator(params=params, settings=settings)
    accel = simulator.run(samples).hub_acceleration_m_per_s2[140:240, 0]
    estimated = ringing_frequencies_hz(accel, settings.output_step_s, order=16)
    matrices = simulator.matrices
    n = matrices.mass.shape[0]
    inverse_mass = 1.0 / np.diag(matrices.mass)
    state = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-inverse_mass[:, None] * matrices.stiffness,
                       -inverse_mass[:, None] * matrices.damping]])
    true_hz = np.abs(np.linalg.eigvals(state).imag).max() / (2 * np.pi)
    return float(estimated[np.argmin(np.abs(estimated - true_hz))] / true_hz - 1.0)


def cost_per_step_us(params, settings, per_step: int) -> float:
    """Wall time of one output step (µs) over 5 s of smooth rail."""
    steps = 5000
    times = np.arange(steps * per_step) / (1000.0 * per_step)
    rail = 1e-4 * np.sin(2 * np.pi * 7.0 * times)[:, None] * np.linspace(0.5, 1.0, 8)
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=per_step)
    started = time.perf_counter()
    simulator.run(rail.reshape(steps, per_step, 8))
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
        'hertz scheme (Newmark 10, quintic)': config.scheme('hertz'),
    }
    print(f'{"setting":36s} {"rate":>6s} {"accel ≤0.1fs":>12s} {"force ≤0.1fs":>12s} '
          f'{"accel .15-.25":>13s} {"force .15-.25":>13s} {"hub mode":>9s} {"µs/step":>8s}')
    for name, setting in settings.items():
        mode = hub_mode_error(params, setting)
        for rate in (1000.0, 10000.0):
            per_step = int(round(rate / 1000.0))
            current = dataclasses.replace(setting, substeps=max(setting.substeps, per_step))
            scale = rate / 1000.0
            low = smooth_rail_errors(params, current, rate, scale * np.array(BAND_LOW))
            high = smooth_rail_errors(params, current, rate, scale * np.array(BAND_HIGH))
            cost = cost_per_step_us(params, current, per_step)
            print(f'{name:36s} {rate / 1000:4.0f}k {100 * low[0]:11.4f}% {100 * low[1]:11.4f}% '
                  f'{100 * high[0]:12.3f}% {100 * high[1]:12.3f}% {100 * mode:8.2f}% '
                  f'{cost:8.1f}')


if __name__ == '__main__':
    main()
