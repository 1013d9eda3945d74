"""Benchmark of the default sweep (config/study.yaml) end to end, per preset.

For each preset: the 36 runs (Table 2 × paper conditions 1–3, 10 s at 1 ms output, 10
sub-steps, per-sub-step input) through ``run_sweep`` with 2 processes and with 1, next to 36
sequential single ``VehicleSimulator.run`` calls on the same inputs in this process (input
synthesis not included in the single-run time). Run with
``.venv/bin/python benchmarks/bench_sweep.py``.
"""
from __future__ import annotations

import dataclasses
import logging
import time

from railvib_ros.cli.sweep import build_tasks, load_study, run_sweep, task_rail_input
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.track.presets import load_track_config


def main() -> None:
    """Print the timing table."""
    logging.disable(logging.WARNING)
    study = load_study()
    vehicle, track = load_vehicle_config(), load_track_config()
    print(f'{"preset":18s} {"runs":>4s} {"sweep 2 proc (s)":>17s} {"sweep 1 proc (s)":>17s} '
          f'{"36 single runs (s)":>19s}')
    for preset in study.vehicle_presets:
        preset_study = dataclasses.replace(study, vehicle_presets=(preset,))
        tasks = build_tasks(preset_study, vehicle, track)
        started = time.perf_counter()
        run_sweep(tasks, preset_study, jobs=2)
        parallel_s = time.perf_counter() - started
        started = time.perf_counter()
        run_sweep(tasks, preset_study, jobs=1)
        serial_s = time.perf_counter() - started
        single_s = 0.0
        runs = 0
        for task in tasks:
            rail = task_rail_input(task)
            for ks3 in task.ks3_n_per_m:
                simulator = VehicleSimulator(
                    params=task.params.with_elastic_layer(stiffness_n_per_m=ks3),
                    settings=task.settings, input_samples_per_step=rail.shape[1])
                started = time.perf_counter()
                simulator.run(rail)
                single_s += time.perf_counter() - started
                runs += 1
        print(f'{preset:18s} {runs:4d} {parallel_s:17.2f} {serial_s:17.2f} {single_s:19.2f}')


if __name__ == '__main__':
    main()
