"""The grid-study engine of the paper's sweep and of the design study (no ROS).

A grid study is a set of tasks (:class:`GridTask`): every Ks3 of a grid run together on one
synthesised rail input (a track preset and seed under the vehicle's axles). Several tasks often
share that input — the presets of the paper's study, the Cs3 values and track supports of the
design study — so the input is synthesised once per process (:func:`rail_input`, keyed by
:func:`input_key`) and the tasks of one input form one unit of work (:func:`input_groups`) of
an engine: this process, a local process pool (:func:`run_grouped`) or a Dask cluster
(:func:`run_grouped_on_dask`); every engine returns the results in task order. A task's runs
(:func:`batch_runs`) are measured after its settling time (:func:`analysis_slice`,
:func:`run_metrics`). The definitions (``config/study.yaml``, ``config/design_study.yaml``)
share :func:`name_list` and :func:`positive_values`.
"""
from __future__ import annotations

import functools
import logging
import multiprocessing
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Iterable, Sequence, TypeVar

import numpy as np

from railvib_ros.analysis.comfort import comfort_metrics
from railvib_ros.analysis.metrics import DEFAULT_WINDOW_S, wheel_metrics, WheelMetrics
from railvib_ros.config import positive
from railvib_ros.errors import ConfigError
from railvib_ros.model.batch import axle_rail_inputs, run_batch
from railvib_ros.model.parameters import SimulationSettings, VehicleParameters
from railvib_ros.model.outputs import ModelOutputs
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import TrackPreset
from railvib_ros.track.synthesis import RailProfileSynthesizer, SpectrumValidityWarning

__all__ = ['analysis_slice', 'batch_runs', 'GridTask', 'input_groups', 'input_key',
           'local_cluster', 'name_list', 'positive_values', 'rail_input', 'run_grouped',
           'run_grouped_on_dask', 'run_metrics', 'run_unit', 'substeps_for', 'task_rail_input',
           'timed', 'WORKER_ENVIRON']

Task = TypeVar('Task')
Result = TypeVar('Result')


@dataclass(frozen=True)
class GridTask:
    """Every Ks3 of a grid on one rail input: ``track`` synthesised with ``seed`` under the
    axles of ``params``, ``duration_s`` of model time at ``settings``' output step."""

    params: VehicleParameters
    settings: SimulationSettings
    track: TrackPreset
    seed: int
    ks3_n_per_m: tuple[float, ...]
    duration_s: float


def name_list(source: str, key: str, value: Any, what: str) -> tuple[str, ...]:
    """``value`` as names, repeats dropped.

    Raises:
        ConfigError: ``'<source>: <key>: must be a non-empty list of <what>'``.
    """
    if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
        raise ConfigError(f'{source}: {key}: must be a non-empty list of {what}')
    return tuple(dict.fromkeys(value))


def positive_values(values: list[float]) -> str | None:
    """The check (:class:`railvib_ros.config.Field`) of a list of numbers: not empty, each
    > 0."""
    if not values:
        return 'must be a non-empty list'
    problems = [problem for problem in map(positive, values) if problem]
    return f'each value {problems[0]}' if problems else None


def substeps_for(track: TrackPreset, output_step_s: float) -> int:
    """Sub-steps per output step so the model steps at the track's sample rate.

    Raises:
        ConfigError: when sample rate × output step is not a whole number >= 1.
    """
    ratio = track.sample_rate_hz * output_step_s
    substeps = int(round(ratio))
    if substeps < 1 or abs(ratio - substeps) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f'track preset {track.name}: sample rate '
                          f'{track.sample_rate_hz:g} Hz x output step {output_step_s:g} s '
                          'is not a whole number of sub-steps')
    return substeps


@functools.lru_cache(maxsize=1)
def rail_input(track: TrackPreset, seed: int, trailing_m: tuple[float, ...], step_count: int,
               substeps: int) -> np.ndarray:
    """(step_count, substeps, 8) rail heights: ``track`` synthesised with ``seed`` under axles
    ``trailing_m`` behind the front one (the last input is kept: read-only)."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', SpectrumValidityWarning)  # the corrugation bands
        synthesizer = RailProfileSynthesizer.from_preset(track, seed=seed)
    rail = axle_rail_inputs(synthesizer, trailing_m=np.array(trailing_m), step_count=step_count,
                            substeps=substeps, sample_step_m=track.step_m)
    rail.flags.writeable = False  # shared between tasks
    return rail


def input_key(task: GridTask) -> tuple[TrackPreset, int, tuple[float, ...], int, int]:
    """What a task's rail input is a function of (the arguments of :func:`rail_input`)."""
    return (task.track, task.seed, tuple(float(d) for d in trailing_distances_m(task.params)),
            int(round(task.duration_s / task.settings.output_step_s)), task.settings.substeps)


def task_rail_input(task: GridTask) -> np.ndarray:
    """(N, substeps, 8) rail heights of a task; tasks of one input that run one after the
    other share one synthesis. Read-only."""
    return rail_input(*input_key(task))


def batch_runs(task: GridTask) -> tuple[float, list[ModelOutputs[np.ndarray]]]:
    """(P0, the outputs of each Ks3 of ``task``): linear contact, all Ks3 at once
    (:func:`railvib_ros.model.batch.run_batch`)."""
    batch = run_batch(task.params, task.settings, np.array(task.ks3_n_per_m),
                      task_rail_input(task))
    return batch.static_load_n, [ModelOutputs(
        time_s=batch.time_s, hub_acceleration_m_per_s2=batch.hub_acceleration_m_per_s2[run],
        contact_force_n=batch.contact_force_n[run], contact_lost=batch.contact_lost[run],
        floor_acceleration_m_per_s2=batch.floor_acceleration_m_per_s2[run])
        for run in range(len(task.ks3_n_per_m))]


def analysis_slice(time_s: np.ndarray, start_s: float) -> slice:
    """Steps at or after ``start_s`` (s); the whole record when it is shorter.

    Raises:
        ConfigError: when fewer than 2 steps remain.
    """
    first = int(np.searchsorted(time_s, start_s - 1e-12))
    if time_s.size - first < 2:
        raise ConfigError(f'analysis_start_s {start_s:g} s leaves no data in a '
                          f'{time_s[-1]:g} s run')
    return slice(first, None)


def run_metrics(run: ModelOutputs[np.ndarray], *, start_s: float, static_load_n: float,
                step_s: float, window_s: float = DEFAULT_WINDOW_S,
                ) -> tuple[WheelMetrics, dict[str, np.ndarray]]:
    """The wheel metrics and the car floor's comfort metrics of ``run`` from ``start_s`` on
    (:mod:`railvib_ros.analysis.metrics`, :func:`railvib_ros.analysis.comfort.comfort_metrics`).

    Raises:
        ConfigError: as :func:`analysis_slice`.
    """
    window = analysis_slice(run.time_s, start_s)
    wheels = wheel_metrics(run.hub_acceleration_m_per_s2[window], run.contact_force_n[window],
                           static_load_n=static_load_n, step_s=step_s,
                           contact_lost=run.contact_lost[window], window_s=window_s)
    return wheels, comfort_metrics(run.floor_acceleration_m_per_s2[window], step_s=step_s)


def input_groups(tasks: Sequence[Task], key: Callable[[Task], Hashable]) -> list[list[int]]:
    """Indices of ``tasks`` grouped by ``key`` (their rail input), groups in first-seen order."""
    groups: dict[Hashable, list[int]] = {}
    for index, task in enumerate(tasks):
        groups.setdefault(key(task), []).append(index)
    return list(groups.values())


def run_unit(run: Callable[[Task], Result], tasks: Sequence[Task]) -> list[Result]:
    """``run`` on each of ``tasks`` in turn: one unit of work of an engine."""
    return [run(task) for task in tasks]


def _in_task_order(groups: list[list[int]], unit_results: Iterable[list[Result]],
                   on_done: Callable[[Result], None] | None) -> list[Result]:
    """The results of the units of ``groups`` (as they come) in task order."""
    results: dict[int, Result] = {}
    for group, results_of_unit in zip(groups, unit_results):
        for index, result in zip(group, results_of_unit):
            results[index] = result
            if on_done is not None:
                on_done(result)
    return [results[index] for index in range(sum(map(len, groups)))]


def run_grouped(run: Callable[[Task], Result], tasks: Sequence[Task], *,
                key: Callable[[Task], Hashable], jobs: int = 1,
                on_done: Callable[[Result], None] | None = None) -> list[Result]:
    """``run`` on every task, in ``jobs`` forked processes when > 1, one unit of work per
    group of :func:`input_groups`; the results in task order. ``on_done`` sees each result
    as its unit finishes (a progress bar)."""
    groups = input_groups(tasks, key)
    units = [[tasks[index] for index in group] for group in groups]
    if jobs <= 1 or len(units) <= 1:
        return _in_task_order(groups, (run_unit(run, unit) for unit in units), on_done)
    pool = multiprocessing.get_context('fork').Pool(min(jobs, len(units)))
    try:
        return _in_task_order(groups, pool.imap(functools.partial(run_unit, run), units),
                              on_done)
    finally:
        pool.close()
        pool.join()


WORKER_ENVIRON = {'OMP_NUM_THREADS': 1, 'MKL_NUM_THREADS': 1, 'OPENBLAS_NUM_THREADS': 1}
"""The environment of a local Dask worker process: one BLAS thread, as distributed sets by
default, but not its MALLOC_TRIM_THRESHOLD_: with it glibc's dynamic mmap threshold is off and
the model's temporaries are mapped and unmapped at every call (a unit of work took 0.66-0.69 s
instead of 0.38-0.40 s in a spawned process; benchmarks/bench_design.py)."""


def local_cluster(workers: int) -> Any:
    """A ``dask.distributed.LocalCluster`` of ``workers`` single-threaded worker processes
    with :data:`WORKER_ENVIRON` (the caller closes it)."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set({'distributed.nanny.pre-spawn-environ': WORKER_ENVIRON}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=':0')


def run_grouped_on_dask(run: Callable[[Task], Result], tasks: Sequence[Task], *,
                        key: Callable[[Task], Hashable], scheduler_address: str | None = None,
                        workers: int = 1, on_done: Callable[[Result], None] | None = None,
                        on_dashboard: Callable[[str], None] | None = None,
                        connect_timeout_s: float = 10.0) -> list[Result]:
    """``run`` on every task on Dask (``dask.distributed``), one unit of work per group of
    :func:`input_groups`, the results in task order: on the cluster whose scheduler is at
    ``scheduler_address``, or on a local cluster of ``workers`` single-threaded worker
    processes started here (and closed after). ``on_dashboard`` gets the dashboard's link,
    ``on_done`` each result as its unit finishes.

    Raises:
        ConfigError: dask.distributed is not installed, or the scheduler is not reachable.
    """
    try:
        from dask.distributed import as_completed, Client
    except ImportError:
        raise ConfigError('dask.distributed is not installed (pip install distributed); '
                          'or run with --jobs N in local processes') from None
    # distributed logs every worker's start and stop at INFO; its warnings and errors stay
    logging.getLogger('distributed').setLevel(max(logging.WARNING,
                                                  logging.getLogger().getEffectiveLevel()))
    cluster = None
    try:
        if scheduler_address is None:
            cluster = local_cluster(workers)
            client = Client(cluster)
        else:
            client = Client(scheduler_address, timeout=f'{connect_timeout_s}s')
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ConfigError(f'cannot reach the Dask scheduler at {scheduler_address}: '
                          f'{" ".join(str(exc).split())}') from None
    try:
        if on_dashboard is not None and client.dashboard_link:
            on_dashboard(client.dashboard_link)
        groups = input_groups(tasks, key)
        futures = client.map(functools.partial(run_unit, run),
                             [[tasks[index] for index in group] for group in groups],
                             pure=False)
        if on_done is not None:
            for future in as_completed(futures):
                for result in future.result():
                    on_done(result)
        return _in_task_order(groups, client.gather(futures), None)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def timed(function: Callable[[], Result]) -> tuple[Result, float]:
    """(result, wall seconds) of ``function()``."""
    started = time.perf_counter()
    return function(), time.perf_counter() - started
