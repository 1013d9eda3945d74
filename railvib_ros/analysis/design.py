"""The elastic-layer design study: a Ks3 × Cs3 × speed × excitation × track-support grid with
N seeds (no ROS).

Every grid point runs the linear-contact model (:func:`railvib_ros.model.batch.run_batch`, all
Ks3 of a (excitation, track support, speed, seed, Cs3) at once on one synthesised input, the
same input under every track support) and gives one row of
the tidy table (:data:`TABLE_COLUMNS`): its inputs, its seed, and the run's metrics, each the
worst over the 8 wheels (hub acceleration RMS and peak, dynamic load factor max P/P0,
unloading ΔP/P0, contact-loss time from the linear law — the time its force is ≤ 0) and the
car floor's ISO 2631-1 Wk RMS and Sperling Wz above the car centre.

Statistics over the seeds (:func:`summarise`) per grid point: the mean, the seeds' interval
(the ``interval`` central fraction, e.g. 5-95 %) and the confidence interval of the mean
(Student t). Which Ks3 minimises a metric (:func:`minimising_interval`): the Ks3 of the lowest
mean, and every Ks3 whose mean exceeds it by no more than the scatter explains — the seeds are
paired (seed s is the same track under every Ks3), so the test is on the paired differences:
a Ks3 is worse when the confidence interval of its mean difference to the best lies above 0.
The minimum is distinguishable from the scatter when some Ks3 of the grid is worse.
"""
from __future__ import annotations

import csv
import dataclasses
import functools
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import scipy.stats

from railvib_ros.analysis.comfort import comfort_metrics
from railvib_ros.analysis.metrics import wheel_metrics
from railvib_ros.analysis.runs import input_groups, rail_input, run_grouped, run_unit
from railvib_ros.analysis.study import analysis_slice, substeps_for
from railvib_ros.config import (
    check_keys, config_path, Field, in_range, load_yaml, one_of, positive, validate)
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.model.batch import run_batch
from railvib_ros.model.parameters import ContactModel, SimulationSettings, VehicleParameters
from railvib_ros.model.presets import VehicleConfig
from railvib_ros.model.simulator import ModelOutputs, VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import TrackConfig, TrackPreset

__all__ = ['analysis_start_s', 'at_speed', 'DESIGN_FILE', 'DesignDefinition', 'DesignTask',
           'INPUT_COLUMNS', 'load_design', 'local_cluster', 'METRICS', 'minimising_interval',
           'MinimisingInterval', 'paired_summary', 'PointSummary', 'read_table', 'run_design',
           'run_design_on_dask', 'run_task',
           'summarise', 'TABLE_COLUMNS', 'tasks_of', 'timed', 'WORKER_ENVIRON', 'write_table']

DESIGN_FILE = 'design_study.yaml'
INPUT_COLUMNS = ('excitation', 'track_support', 'speed_m_per_s', 'cs3_n_s_per_m',
                 'ks3_n_per_m', 'seed')
_TEXT_COLUMNS = ('excitation', 'track_support')
METRICS = ('hub_accel_rms_m_per_s2', 'hub_accel_peak_m_per_s2', 'dynamic_load_factor',
           'unloading_ratio', 'contact_loss_time_s', 'floor_awk_m_per_s2', 'floor_sperling_wz')
"""Per run, each the worst wheel's (the car floor centre's for the last two)."""
TABLE_COLUMNS = INPUT_COLUMNS + METRICS
_SCALARS: dict[str, Field] = {
    'seeds': Field(int, in_range(1, 1000)), 'duration_s': Field(float, positive),
    'output_step_s': Field(float, positive),
    'analysis_start_s': Field(float, lambda v: None if v >= 0 else 'must be >= 0'),
    'interval': Field(float, lambda v: None if 0 < v < 1 else 'must be in (0, 1)'),
    'contact_model': Field(str, one_of(*(m.value for m in ContactModel))),
}
_LISTS = ('cs3_n_s_per_m', 'speeds_m_per_s')
_NAME_LISTS = {'excitations': 'track presets', 'track_supports': 'track supports'}
_CENTRE = 1   # the car floor point above the car centre (FLOOR_POINT_NAMES)


@dataclass(frozen=True)
class DesignDefinition:
    """A design study (see ``config/design_study.yaml``)."""

    vehicle_preset: str
    ks3_n_per_m: tuple[float, ...]
    cs3_n_s_per_m: tuple[float, ...]
    speeds_m_per_s: tuple[float, ...]
    excitations: tuple[str, ...]
    track_supports: tuple[str, ...]
    seeds: int
    duration_s: float
    output_step_s: float
    analysis_start_s: float
    interval: float
    contact_model: str


def _positive_list(source: str, key: str, value: Any) -> tuple[float, ...]:
    if not (isinstance(value, list) and value and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and v > 0 for v in value)):
        raise ConfigError(f'{source}: {key}: must be a non-empty list of numbers > 0')
    if len(set(value)) != len(value):
        raise ConfigError(f'{source}: {key}: has repeated values')
    return tuple(sorted(float(v) for v in value))


def _ks3_grid(source: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, list):
        return _positive_list(source, 'ks3_n_per_m', value)
    if not isinstance(value, dict) or set(value) != {'log_start', 'log_stop', 'count'}:
        raise ConfigError(f'{source}: ks3_n_per_m: must be a list of numbers > 0 or '
                          '{log_start, log_stop, count}')
    start, stop = _positive_list(source, 'ks3_n_per_m', [value['log_start'], value['log_stop']])
    count = value['count']
    if value['log_stop'] <= value['log_start']:
        raise ConfigError(f'{source}: ks3_n_per_m: the grid is empty or inverted '
                          f'(log_start {value["log_start"]:g} >= log_stop {value["log_stop"]:g})')
    if isinstance(count, bool) or not isinstance(count, int) or not 2 <= count <= 200:
        raise ConfigError(f'{source}: ks3_n_per_m: count must be an integer in [2, 200]')
    return tuple(float(v) for v in np.geomspace(start, stop, count))


def load_design(path: Path | str | None = None, **overrides: Any) -> DesignDefinition:
    """Load and validate ``design_study.yaml`` (the package's own unless ``path``); keyword
    ``overrides`` replace keys of the file before validation (the command line's).

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = Path(path) if path is not None else config_path(DESIGN_FILE)
    data = {**load_yaml(source), **{k: v for k, v in overrides.items() if v is not None}}
    where = str(source)
    check_keys(data, ('vehicle_preset', 'ks3_n_per_m') + tuple(_NAME_LISTS) + _LISTS
               + tuple(_SCALARS), source=where)
    scalars = validate({key: data[key] for key in _SCALARS}, _SCALARS, source=where)
    names: dict[str, tuple[str, ...]] = {}
    for key, what in _NAME_LISTS.items():
        value = data[key]
        if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
            raise ConfigError(f'{where}: {key}: must be a non-empty list of {what}')
        names[key] = tuple(dict.fromkeys(value))
    if not isinstance(data['vehicle_preset'], str):
        raise ConfigError(f'{where}: vehicle_preset: must be a preset name')
    return DesignDefinition(
        vehicle_preset=data['vehicle_preset'], ks3_n_per_m=_ks3_grid(where, data['ks3_n_per_m']),
        excitations=names['excitations'], track_supports=names['track_supports'],
        cs3_n_s_per_m=_positive_list(where, 'cs3_n_s_per_m', data['cs3_n_s_per_m']),
        speeds_m_per_s=_positive_list(where, 'speeds_m_per_s', data['speeds_m_per_s']),
        **scalars)


@dataclass(frozen=True)
class DesignTask:
    """One (excitation, track support, speed, seed, Cs3): every Ks3 of the grid on one rail
    input."""

    params: VehicleParameters
    track_support: str
    settings: SimulationSettings
    track: TrackPreset
    seed: int
    cs3_n_s_per_m: float
    ks3_n_per_m: tuple[float, ...]
    design: DesignDefinition


def at_speed(preset: TrackPreset, speed_m_per_s: float) -> TrackPreset:
    """``preset`` run at another speed: the same wavelengths (a band in Hz is converted at the
    preset's own speed), the same sample rate in time.

    Raises:
        ConfigError: the band is no longer below the Nyquist frequency at this speed.
    """
    from railvib_ros.track.synthesis import check_nyquist

    moved = dataclasses.replace(preset, speed_m_per_s=speed_m_per_s,
                                band_wavelength_m=preset.band().wavelengths_m,
                                band_frequency_hz=None)
    try:
        check_nyquist(moved.band(), speed_m_per_s, moved.sample_rate_hz)
    except ParameterRangeError as exc:
        raise ConfigError(f'excitation {preset.name} at {speed_m_per_s:g} m/s: {exc}') from None
    return moved


def _check_defects_on_the_run(preset: TrackPreset, design: DesignDefinition,
                              params: VehicleParameters) -> None:
    """Every defect of ``preset`` lies where the whole vehicle passes it during the analysed
    part of a run.

    Raises:
        ConfigError: naming the defect and the stretch of track the run covers.
    """
    behind = float(trailing_distances_m(params).max())
    first_m = analysis_start_s(params, preset, design) * preset.speed_m_per_s
    last_m = design.duration_s * preset.speed_m_per_s - behind
    for defect in preset.defects:
        start, end = defect.extent_m
        if start < first_m or end > last_m:
            raise ConfigError(f'excitation {preset.name} at {preset.speed_m_per_s:g} m/s: '
                              f'the defect at {start:g}-{end:g} m lies outside the track '
                              f'all axles cross in the analysed {first_m:.4g}-{last_m:.4g} m')


def tasks_of(design: DesignDefinition, vehicle: VehicleConfig,
             track: TrackConfig) -> list[DesignTask]:
    """The tasks of ``design``, ordered so that those of one rail input follow each other.

    Raises:
        ConfigError: an unknown vehicle preset, excitation or track support, a speed the
            sampling cannot carry, a sample rate that does not divide into the output step.
    """
    params = vehicle.preset(design.vehicle_preset)
    supported = {support: vehicle.preset(design.vehicle_preset, track_support=support)
                 for support in design.track_supports}
    tasks = []
    for name in design.excitations:
        base = track.preset(name)
        for speed in design.speeds_m_per_s:
            preset = at_speed(base, speed)
            settings = dataclasses.replace(
                vehicle.simulation, output_step_s=design.output_step_s,
                substeps=substeps_for(preset, design.output_step_s),
                contact_model=ContactModel(design.contact_model))
            start_s = analysis_start_s(params, preset, design)
            if start_s > design.duration_s - 1.0:
                raise ConfigError(f'excitation {name} at {speed:g} m/s: the rear axle leaves '
                                  f'the fade-in after {start_s:.3g} s, less than 1 s before '
                                  f'the end of a {design.duration_s:g} s run')
            _check_defects_on_the_run(preset, design, params)
            for seed in range(1, design.seeds + 1):
                for support, on_support in supported.items():
                    for cs3 in design.cs3_n_s_per_m:
                        tasks.append(DesignTask(
                            params=on_support.with_elastic_layer(damping_n_s_per_m=cs3),
                            track_support=support, settings=settings, track=preset,
                            seed=seed, cs3_n_s_per_m=cs3, ks3_n_per_m=design.ks3_n_per_m,
                            design=design))
    return tasks


def _input_of(task: DesignTask) -> tuple[TrackPreset, int, tuple[float, ...], int, int]:
    """What a task's rail input is a function of (:func:`railvib_ros.analysis.runs.rail_input`)."""
    return (task.track, task.seed, tuple(float(d) for d in trailing_distances_m(task.params)),
            int(round(task.design.duration_s / task.settings.output_step_s)),
            task.settings.substeps)


def analysis_start_s(params: VehicleParameters, track: TrackPreset,
                     design: DesignDefinition) -> float:
    """When the rear axle has left the profile's fade-in (s), not before the design's start."""
    behind = float(trailing_distances_m(params).max())
    return max(design.analysis_start_s, (behind + track.fade_in_length_m) / track.speed_m_per_s)


def _runs(task: DesignTask) -> tuple[float, list[ModelOutputs[np.ndarray]]]:
    """(P0, the outputs of each Ks3): linear contact all at once (run_batch), Hertz contact
    one run after the other (VehicleSimulator)."""
    rail = rail_input(*_input_of(task))
    if task.settings.contact_model is ContactModel.LINEAR:
        batch = run_batch(task.params, task.settings, np.array(task.ks3_n_per_m), rail)
        return batch.static_load_n, [ModelOutputs(
            time_s=batch.time_s, hub_acceleration_m_per_s2=batch.hub_acceleration_m_per_s2[run],
            contact_force_n=batch.contact_force_n[run], contact_lost=batch.contact_lost[run],
            floor_acceleration_m_per_s2=batch.floor_acceleration_m_per_s2[run])
            for run in range(len(task.ks3_n_per_m))]
    runs: list[ModelOutputs[np.ndarray]] = []
    for ks3 in task.ks3_n_per_m:
        simulator = VehicleSimulator(params=task.params.with_elastic_layer(stiffness_n_per_m=ks3),
                                     settings=task.settings,
                                     input_samples_per_step=task.settings.substeps)
        simulator.start_on_rail(rail[0, 0])
        runs.append(simulator.run(rail))
    return simulator.matrices.contact.static_load_n, runs


def run_task(task: DesignTask) -> list[dict[str, Any]]:
    """The table rows of one task, one per Ks3."""
    static_load_n, runs = _runs(task)
    step_s = task.settings.output_step_s
    rows = []
    for ks3, run in zip(task.ks3_n_per_m, runs):
        window = analysis_slice(run.time_s, analysis_start_s(task.params, task.track,
                                                             task.design))
        wheels = wheel_metrics(run.hub_acceleration_m_per_s2[window],
                               run.contact_force_n[window], static_load_n=static_load_n,
                               step_s=step_s, contact_lost=run.contact_lost[window]).values
        accel = run.hub_acceleration_m_per_s2[window]
        comfort = comfort_metrics(run.floor_acceleration_m_per_s2[window], step_s=step_s)
        rows.append({
            'excitation': task.track.name, 'track_support': task.track_support,
            'speed_m_per_s': task.track.speed_m_per_s,
            'cs3_n_s_per_m': task.cs3_n_s_per_m, 'ks3_n_per_m': float(ks3), 'seed': task.seed,
            'hub_accel_rms_m_per_s2': float(np.max(wheels['accel_rms_m_per_s2'])),
            'hub_accel_peak_m_per_s2': float(np.max(np.abs(accel))),
            'dynamic_load_factor': float(np.max(wheels['dynamic_load_factor'])),
            'unloading_ratio': float(np.max(wheels['unloading_ratio'])),
            'contact_loss_time_s': float(np.max(wheels['contact_loss_time_s'])),
            'floor_awk_m_per_s2': float(comfort['iso2631_awk_m_per_s2'][_CENTRE]),
            'floor_sperling_wz': float(comfort['sperling_wz'][_CENTRE])})
    return rows


def run_design(tasks: Sequence[DesignTask], *, jobs: int = 1,
               on_runs_done: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """All rows of ``tasks`` (in ``jobs`` local processes when > 1, the tasks of one rail
    input in one process), in task order; ``on_runs_done`` gets each task's run count as it
    finishes (a progress bar)."""
    done = None if on_runs_done is None else lambda rows: on_runs_done(len(rows))
    return [row for rows in run_grouped(run_task, tasks, key=_input_of, jobs=jobs,
                                        on_done=done) for row in rows]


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


def run_design_on_dask(tasks: Sequence[DesignTask], *, scheduler_address: str | None = None,
                       workers: int = 1, on_runs_done: Callable[[int], None] | None = None,
                       on_dashboard: Callable[[str], None] | None = None,
                       connect_timeout_s: float = 10.0) -> list[dict[str, Any]]:
    """All rows of ``tasks`` computed on Dask (``dask.distributed``), in task order: on the
    cluster whose scheduler is at ``scheduler_address``, or on a local cluster of ``workers``
    single-threaded worker processes started here (and closed after). The same
    :func:`run_task` runs on the workers, so the rows are those of :func:`run_design`.
    ``on_dashboard`` gets the dashboard's link, ``on_runs_done`` as :func:`run_design`.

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
        groups = input_groups(tasks, _input_of)
        futures = client.map(functools.partial(run_unit, run_task),
                             [[tasks[index] for index in group] for group in groups],
                             pure=False)
        for future in as_completed(futures):
            if on_runs_done is not None:
                on_runs_done(sum(len(rows) for rows in future.result()))
        rows: dict[int, list[dict[str, Any]]] = {}
        for group, unit_rows in zip(groups, client.gather(futures)):
            rows.update(zip(group, unit_rows))
        return [row for index in range(len(tasks)) for row in rows[index]]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_table(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """The tidy table as CSV (:data:`TABLE_COLUMNS`, one row per run), written whole or not at
    all (a temporary file renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f'.{path.name}.{os.getpid()}.partial')
    with partial.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=TABLE_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    partial.replace(path)
    return path


def read_table(path: Path) -> list[dict[str, Any]]:
    """Rows of a table written by :func:`write_table` (numbers as floats, seed as int)."""
    with path.open(newline='', encoding='utf-8') as stream:
        return [{key: value if key in _TEXT_COLUMNS else
                 int(value) if key == 'seed' else float(value) for key, value in row.items()}
                for row in csv.DictReader(stream)]


@dataclass(frozen=True)
class PointSummary:
    """A metric over the seeds at each Ks3 of one (excitation, track support, speed, Cs3).

    Attributes:
        ks3_n_per_m: (k,) the grid.
        values: (k, seeds) the metric per Ks3 and seed (seeds in the same order at every Ks3).
        mean, seeds_low, seeds_high, mean_low, mean_high: (k,) the mean, the seeds' central
            interval and the confidence interval of the mean.
    """

    ks3_n_per_m: np.ndarray
    values: np.ndarray
    mean: np.ndarray
    seeds_low: np.ndarray
    seeds_high: np.ndarray
    mean_low: np.ndarray
    mean_high: np.ndarray


def _t_half_width(values: np.ndarray, interval: float, axis: int = -1) -> np.ndarray:
    count = values.shape[axis]
    if count < 2:
        return np.full(np.delete(values.shape, axis), np.inf)
    spread = np.std(values, axis=axis, ddof=1) / math.sqrt(count)
    return scipy.stats.t.ppf(0.5 + interval / 2, count - 1) * spread


def summarise(rows: Sequence[dict[str, Any]], metric: str, *, excitation: str,
              track_support: str, speed_m_per_s: float, cs3_n_s_per_m: float,
              interval: float) -> PointSummary:
    """The seeds' statistics of ``metric`` at each Ks3 of one (excitation, track support,
    speed, Cs3).

    Raises:
        ValueError: no rows there, or not every Ks3 run with the same seeds.
    """
    chosen = [r for r in rows if r['excitation'] == excitation
              and r['track_support'] == track_support and r['speed_m_per_s'] == speed_m_per_s
              and r['cs3_n_s_per_m'] == cs3_n_s_per_m]
    ks3 = np.array(sorted({r['ks3_n_per_m'] for r in chosen}))
    seeds = sorted({r['seed'] for r in chosen})
    if not chosen or len(chosen) != ks3.size * len(seeds):
        raise ValueError(f'{excitation} on {track_support} at {speed_m_per_s:g} m/s, Cs3 '
                         f'{cs3_n_s_per_m:g}: rows missing or not every Ks3 run with the same '
                         'seeds')
    table = {(r['ks3_n_per_m'], r['seed']): r[metric] for r in chosen}
    return paired_summary(ks3, np.array([[table[k, s] for s in seeds] for k in ks3]), interval)


def paired_summary(ks3_n_per_m: np.ndarray, values: np.ndarray,
                   interval: float) -> PointSummary:
    """The :class:`PointSummary` of ``values`` (k, seeds): seed s is the same input at
    every Ks3."""
    ks3 = np.asarray(ks3_n_per_m, dtype=float)
    tail = 50.0 * (1.0 - interval)
    half = _t_half_width(values, interval)
    mean = values.mean(axis=1)
    return PointSummary(ks3_n_per_m=ks3, values=values, mean=mean,
                        seeds_low=np.percentile(values, tail, axis=1),
                        seeds_high=np.percentile(values, 100.0 - tail, axis=1),
                        mean_low=mean - half, mean_high=mean + half)


@dataclass(frozen=True)
class MinimisingInterval:
    """Which Ks3 minimise a metric, and how sure (see the module docstring).

    Attributes:
        best_ks3_n_per_m: the Ks3 of the lowest mean.
        low_ks3_n_per_m, high_ks3_n_per_m: the range of the Ks3 not worse than the best.
        worse: (k,) True where a Ks3 is worse than the best beyond the scatter.
        distinguishable: some Ks3 of the grid is worse.
        interior: the best Ks3 is not at an end of the grid.
    """

    best_ks3_n_per_m: float
    low_ks3_n_per_m: float
    high_ks3_n_per_m: float
    worse: np.ndarray
    distinguishable: bool
    interior: bool


def minimising_interval(summary: PointSummary, interval: float) -> MinimisingInterval:
    """The Ks3 that minimise the metric of ``summary``, tested on paired seed differences."""
    best = int(np.argmin(summary.mean))
    differences = summary.values - summary.values[best]           # (k, seeds), paired
    low = differences.mean(axis=1) - _t_half_width(differences, interval)
    worse = low > 0.0
    worse[best] = False
    kept = summary.ks3_n_per_m[~worse]
    return MinimisingInterval(
        best_ks3_n_per_m=float(summary.ks3_n_per_m[best]),
        low_ks3_n_per_m=float(kept.min()), high_ks3_n_per_m=float(kept.max()), worse=worse,
        distinguishable=bool(worse.any()), interior=0 < best < summary.ks3_n_per_m.size - 1)


def timed(function: Callable[[], Any]) -> tuple[Any, float]:
    """(result, wall seconds) of ``function()``."""
    started = time.perf_counter()
    return function(), time.perf_counter() - started
