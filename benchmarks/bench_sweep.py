"""Benchmark of the default sweep (config/study.yaml) end to end, per preset.

For each preset: the 36 runs (Table 2 × paper conditions 1–3, 10 s at 1 ms output, 10
sub-steps, per-sub-step input) through ``run_sweep`` with 2 processes and with 1; in this
process, the synthesis of the 3 conditions' inputs, ``run_batch`` on them (the 12 Ks3 of a
condition together, :mod:`railvib_ros.model.filterbank`), and 36 single
``VehicleSimulator.run`` calls on the same inputs computed as a whole and stepped (every step
pushed). Run with ``.venv/bin/python benchmarks/bench_sweep.py``.
"""
from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from railvib_ros.analysis.grid import rail_input, task_rail_input
from railvib_ros.analysis.study import build_tasks, load_study, run_sweep, run_task
from railvib_ros.model.batch import run_batch
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reference import run_step_by_step as _run_step_by_step
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.threads import limit_blas_threads
from railvib_ros.track.presets import load_track_config


def main() -> None:
    """Print the timing table."""
    logging.disable(logging.WARNING)
    limit_blas_threads()   # as the sweep command does (railvib_ros.cli)
    study = load_study()
    vehicle, track = load_vehicle_config(), load_track_config()
    print(f'{"preset":18s} {"runs":>4s} {"sweep 2 proc (s)":>16s} {"sweep 1 proc (s)":>16s} '
          f'{"synthesis (s)":>13s} {"run_batch (s)":>13s} {"36 whole (s)":>12s} '
          f'{"36 stepped (s)":>14s}')
    for preset in study.vehicle_presets:
        preset_study = dataclasses.replace(study, vehicle_presets=(preset,))
        tasks = build_tasks(preset_study, vehicle, track)
        run_task(tasks[0])   # warm up (imports, caches) before the forked workers copy us
        started = time.perf_counter()
        run_sweep(tasks, preset_study, jobs=2)
        parallel_s = time.perf_counter() - started
        started = time.perf_counter()
        run_sweep(tasks, preset_study, jobs=1)
        serial_s = time.perf_counter() - started
        rail_input.cache_clear()   # each input synthesised here, not taken from the sweep's
        started = time.perf_counter()
        rails = [task_rail_input(task) for task in tasks]
        synthesis_s = time.perf_counter() - started
        started = time.perf_counter()
        for task, rail in zip(tasks, rails):
            run_batch(task.params, task.settings, np.array(task.ks3_n_per_m), rail)
        batch_s = time.perf_counter() - started
        whole_s = stepped_s = 0.0
        runs = 0
        for task, rail in zip(tasks, rails):
            for ks3 in task.ks3_n_per_m:
                simulators = [VehicleSimulator(
                    params=task.params.with_elastic_layer(stiffness_n_per_m=ks3),
                    settings=task.settings, input_samples_per_step=rail.shape[1])
                    for _ in range(2)]
                started = time.perf_counter()
                simulators[0].run(rail)
                whole_s += time.perf_counter() - started
                started = time.perf_counter()
                _run_step_by_step(simulators[1], rail)
                stepped_s += time.perf_counter() - started
                runs += 1
        print(f'{preset:18s} {runs:4d} {parallel_s:16.2f} {serial_s:16.2f} {synthesis_s:13.2f} '
              f'{batch_s:13.2f} {whole_s:12.2f} {stepped_s:14.2f}')


if __name__ == '__main__':
    main()
