"""Benchmark of the design study's engines: runs per second, one process vs a local process
pool vs a local Dask cluster, for linear and for Hertz contact (railvib_ros.analysis.design).

A small grid of the default design (config/design_study.yaml) on FRA class 6 at 80 km/h
(1 kHz input, 8 s runs) on a rigid track: linear contact 9 Ks3 × 3 Cs3 × 8 seeds (216 runs,
all Ks3 of a point in one batch), Hertz contact 3 Ks3 × 1 Cs3 × 4 seeds (12 runs, each
stepped); and the linear case on the ballasted track support zhai_2004 (49 DOFs instead of
25). Dask runs on a
cluster started once for the benchmark and reached by its address (the ``--scheduler`` path);
a local cluster started for one call (the default path) is timed apart. Every engine's table
is checked equal to the one-process table.
Run with ``.venv/bin/python benchmarks/bench_design.py`` (``--workers N``, default 2).
"""
from __future__ import annotations

import argparse
import logging
import time

from railvib_ros.analysis.design import load_design, run_design, run_design_on_dask, tasks_of
from railvib_ros.analysis.grid import local_cluster
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.threads import limit_blas_threads
from railvib_ros.track.presets import load_track_config

CASES = {
    'linear': dict(contact_model='linear', seed_count=8, track_supports=['rigid']),
    'hertz': dict(contact_model='hertz', seed_count=4, cs3_n_s_per_m=[2.0e4],
                  track_supports=['rigid'],
                  ks3_n_per_m={'log_start': 1.0e6, 'log_stop': 1.0e10, 'count': 3}),
    'ballast': dict(contact_model='linear', seed_count=8, track_supports=['zhai_2004']),
}


def main() -> None:
    """Print runs per second per engine and case."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--workers', type=int, default=2)
    workers = parser.parse_args().workers
    logging.getLogger('distributed').setLevel(logging.ERROR)
    limit_blas_threads()
    vehicle, track = load_vehicle_config(), load_track_config()
    cluster = local_cluster(workers)
    # the workers import the package and build their first tables before anything is timed,
    # as the forked pool inherits this process's (the first figures paid it: 74 vs 104 runs/s)
    warm_up = tasks_of(load_design(excitations=['fra_class_6_metro'], speeds_m_per_s=[22.22],
                                   duration_s=8.0, seed_count=workers, cs3_n_s_per_m=[2.0e4],
                                   track_supports=['rigid']),
                       vehicle, track)
    run_design_on_dask(warm_up, scheduler_address=cluster.scheduler_address)
    print(f'{"case":8s} {"runs":>5s} {"1 process (runs/s)":>19s} '
          f'{f"{workers} processes":>13s} {f"Dask {workers} workers":>15s} {"x 1 process":>11s}')
    for name, changes in CASES.items():
        design = load_design(excitations=['fra_class_6_metro'], speeds_m_per_s=[22.22],
                             duration_s=8.0, **changes)
        tasks = tasks_of(design, vehicle, track)
        rates, tables = [], []
        for engine in (lambda: run_design(tasks), lambda: run_design(tasks, jobs=workers),
                       lambda: run_design_on_dask(
                           tasks, scheduler_address=cluster.scheduler_address)):
            started = time.perf_counter()
            tables.append(engine())
            rates.append(len(tables[-1]) / (time.perf_counter() - started))
        assert tables[1] == tables[0] and tables[2] == tables[0], 'engines disagree'
        print(f'{name:8s} {len(tables[0]):5d} {rates[0]:19.1f} {rates[1]:13.1f} '
              f'{rates[2]:15.1f} {rates[2] / rates[0]:11.2f}')
    cluster.close()
    started = time.perf_counter()
    run_design_on_dask(tasks[:1], workers=workers)
    print(f'a local Dask cluster of {workers} workers with one task: '
          f'{time.perf_counter() - started:.1f} s (start-up and shutdown included)')


if __name__ == '__main__':
    main()
