"""The paper's stiffness study as data and a runner (no ROS, no command line).

A study (``config/study.yaml``, :func:`load_study`) is Ks3 values × track conditions × seeds ×
vehicle presets. Every (preset, condition, seed) is one task: the rail input under each axle is
synthesised once at the axle's own track position, and all Ks3 values of the task run together
over it (:func:`railvib_ros.model.batch.run_batch`, linear contact) on the engine of
:mod:`railvib_ros.analysis.grid`; tasks may run in parallel processes. A :class:`SweepResult`
holds one row per run per wheel: ``preset, condition, seed, ks3_n_per_m, wheel``, the wheel
metrics of :mod:`railvib_ros.analysis.metrics` and the run's ride-comfort values
(:mod:`railvib_ros.analysis.comfort`). The ``sweep`` command
(:mod:`railvib_ros.cli.sweep`) parses its options into a study and writes the CSV, figures and
report from the result.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from railvib_ros.analysis.comfort import COMFORT_COLUMNS, comfort_columns
from railvib_ros.analysis.grid import (
    batch_runs, GridTask, input_key, name_list, positive_values, run_grouped, run_metrics,
    substeps_for)
from railvib_ros.analysis.metrics import WHEEL_METRICS
from railvib_ros.analysis.table import write_table
from railvib_ros.config import (
    check_keys, config_path, Field, load_yaml, non_negative, positive, validate)
from railvib_ros.errors import ConfigError
from railvib_ros.model.assembly import WHEEL_NAMES
from railvib_ros.model.parameters import ContactModel, Integrator
from railvib_ros.model.presets import VehicleConfig
from railvib_ros.track.presets import TrackConfig

__all__ = ['build_tasks', 'CSV_COLUMNS', 'load_study', 'run_sweep', 'run_task', 'RUN_KEYS',
           'StudyDefinition', 'SweepResult', 'SweepTask', 'TaskResult', 'write_metrics_csv']

STUDY_FILE = 'study.yaml'
RUN_KEYS = ('preset', 'condition', 'seed', 'ks3_n_per_m', 'wheel')
CSV_COLUMNS = RUN_KEYS + WHEEL_METRICS + COMFORT_COLUMNS
_SCALAR_SCHEMA: dict[str, Field] = {
    'duration_s': Field(float, positive), 'output_step_s': Field(float, positive),
    'analysis_start_s': Field(float, non_negative),
    'fluctuation_window_s': Field(float, positive),
}
_KS3_SCHEMA = {'ks3_n_per_m': Field(list, positive_values)}


@dataclass(frozen=True)
class StudyDefinition:
    """A sweep: which presets, stiffnesses, conditions and seeds, and how to run/measure.

    ``ks3_n_per_m`` ``None`` means Table 2 × each preset's ``sweep_ks3_scale``; ``seeds``
    ``None`` means each condition's own seed. Times in s.
    """

    vehicle_presets: tuple[str, ...]
    ks3_n_per_m: tuple[float, ...] | None
    track_conditions: tuple[str, ...]
    seeds: tuple[int, ...] | None
    duration_s: float
    output_step_s: float
    integrator: Integrator
    analysis_start_s: float
    fluctuation_window_s: float
    report_wheel: str
    excerpt_s: tuple[float, float]


def load_study(path: Path | str | None = None) -> StudyDefinition:
    """Load and validate ``study.yaml`` (the package's own unless ``path`` is given).

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = Path(path) if path is not None else config_path(STUDY_FILE)
    where = str(source)
    data = load_yaml(source)
    keys = ('vehicle_presets', 'ks3_n_per_m', 'track_conditions', 'seeds', 'integrator',
            'report_wheel', 'excerpt_s') + tuple(_SCALAR_SCHEMA)
    check_keys(data, keys, source=where)
    scalars = validate({key: data[key] for key in _SCALAR_SCHEMA}, _SCALAR_SCHEMA, source=where)
    # `table2` or a list of N/m
    ks3_values = None if data['ks3_n_per_m'] == 'table2' else tuple(validate(
        {'ks3_n_per_m': data['ks3_n_per_m']}, _KS3_SCHEMA, source=where)['ks3_n_per_m'])
    seeds = data['seeds']
    if seeds is not None and not (isinstance(seeds, list) and seeds and all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in seeds)):
        raise ConfigError(f'{source}: seeds: must be null or a list of integers >= 0')
    if data['integrator'] not in [i.value for i in Integrator]:
        raise ConfigError(f'{source}: integrator: must be one of newmark, exact')
    if data['report_wheel'] not in WHEEL_NAMES:
        raise ConfigError(f'{source}: report_wheel: must be one of {", ".join(WHEEL_NAMES)}')
    excerpt = data['excerpt_s']
    if not (isinstance(excerpt, list) and len(excerpt) == 2
            and all(isinstance(v, (int, float)) for v in excerpt) and excerpt[0] < excerpt[1]):
        raise ConfigError(f'{source}: excerpt_s: must be [start, end] with start < end (s)')
    return StudyDefinition(
        vehicle_presets=name_list(where, 'vehicle_presets', data['vehicle_presets'], 'names'),
        ks3_n_per_m=ks3_values,
        track_conditions=name_list(where, 'track_conditions', data['track_conditions'],
                                   'names'),
        seeds=None if seeds is None else tuple(seeds), integrator=Integrator(data['integrator']),
        report_wheel=data['report_wheel'], excerpt_s=(float(excerpt[0]), float(excerpt[1])),
        **scalars)


@dataclass(frozen=True)
class SweepTask(GridTask):
    """One (preset, condition, seed): all Ks3 values over one synthesised rail input."""

    preset: str
    study: StudyDefinition


@dataclass(frozen=True)
class TaskResult:
    """Metrics rows (CSV_COLUMNS) and the report wheel's acceleration per Ks3 (k, N)."""

    preset: str
    condition: str
    seed: int
    rows: list[dict[str, Any]]
    time_s: np.ndarray
    ks3_n_per_m: np.ndarray
    report_accel_m_per_s2: np.ndarray
    static_load_n: float
    substeps: int


@dataclass(frozen=True)
class SweepResult:
    """Everything a sweep produced, in task order."""

    study: StudyDefinition
    tasks: list[TaskResult]
    elapsed_s: float

    @property
    def rows(self) -> list[dict[str, Any]]:
        """All CSV rows."""
        return [row for task in self.tasks for row in task.rows]


def run_task(task: SweepTask) -> TaskResult:
    """Synthesise the task's input, run all its Ks3 values, compute the metrics rows."""
    static_load_n, runs = batch_runs(task)
    study = task.study
    rows: list[dict[str, Any]] = []
    for ks3, run in zip(task.ks3_n_per_m, runs):
        wheels, comfort = run_metrics(run, start_s=study.analysis_start_s,
                                      static_load_n=static_load_n, step_s=study.output_step_s,
                                      window_s=study.fluctuation_window_s)
        floor = comfort_columns(comfort)
        for index, wheel in enumerate(WHEEL_NAMES):
            rows.append({'preset': task.preset, 'condition': task.track.name,
                         'seed': task.seed, 'ks3_n_per_m': float(ks3), 'wheel': wheel,
                         **wheels.row(index), **floor})
    wheel_index = WHEEL_NAMES.index(study.report_wheel)
    return TaskResult(preset=task.preset, condition=task.track.name, seed=task.seed,
                      rows=rows, time_s=runs[0].time_s,
                      ks3_n_per_m=np.array(task.ks3_n_per_m, dtype=float),
                      report_accel_m_per_s2=np.stack(
                          [run.hub_acceleration_m_per_s2[:, wheel_index] for run in runs]),
                      static_load_n=static_load_n, substeps=task.settings.substeps)


def build_tasks(study: StudyDefinition, vehicle: VehicleConfig,
                track: TrackConfig) -> list[SweepTask]:
    """One task per (preset, condition, seed) of ``study``.

    Raises:
        ConfigError: unknown preset or condition, or a condition whose sample rate does not
            divide into the output step.
    """
    tasks = []
    for preset_name in study.vehicle_presets:
        params = vehicle.preset(preset_name)
        ks3 = (tuple(v * params.sweep_ks3_scale for v in vehicle.table2_ks3_n_per_m)
               if study.ks3_n_per_m is None else study.ks3_n_per_m)
        for condition_name in study.track_conditions:
            condition = track.preset(condition_name)
            settings = dataclasses.replace(
                vehicle.simulation, output_step_s=study.output_step_s,
                substeps=substeps_for(condition, study.output_step_s),
                contact_model=ContactModel.LINEAR, integrator=study.integrator)
            for seed in (study.seeds or (condition.seed,)):
                tasks.append(SweepTask(preset=preset_name, params=params, settings=settings,
                                       track=condition, seed=seed, ks3_n_per_m=ks3,
                                       duration_s=study.duration_s, study=study))
    return tasks


def run_sweep(tasks: Sequence[SweepTask], study: StudyDefinition, *, jobs: int = 1,
              on_runs_done: Callable[[int], None] | None = None) -> SweepResult:
    """Run ``tasks`` (in ``jobs`` processes when > 1); results in task order.
    ``on_runs_done(n)`` is called as each task's n runs finish (a progress bar)."""
    started = time.perf_counter()
    results = run_grouped(run_task, tasks, key=input_key, jobs=jobs, on_done=(
        None if on_runs_done is None else lambda result: on_runs_done(len(result.ks3_n_per_m))))
    return SweepResult(study=study, tasks=results, elapsed_s=time.perf_counter() - started)


def write_metrics_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """Write the metrics rows (columns :data:`CSV_COLUMNS`, 10 significant digits)."""
    return write_table(path, CSV_COLUMNS, rows, significant_digits=10)
