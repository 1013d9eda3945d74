"""The elastic-layer design study: a Ks3 × Cs3 × speed × excitation × track-support grid with
N seeds (no ROS).

Every grid point runs the linear-contact model (:func:`railvib_ros.model.batch.run_batch`, all
Ks3 of a (excitation, track support, speed, seed, Cs3) at once on one synthesised input, the
same input under every track support) and gives one row of
the tidy table (:data:`TABLE_COLUMNS`): its inputs, its seed, and the run's metrics, each the
worst over the 8 wheels (hub acceleration RMS and peak, dynamic load factor max P/P0,
unloading ΔP/P0, contact-loss time from the linear law — the time its force is ≤ 0) and the
car floor's ISO 2631-1 Wk RMS and Sperling Wz above the car centre.

The tasks run on the engine of :mod:`railvib_ros.analysis.grid` (this process, a local
process pool or Dask). Statistics over the seeds (:func:`summarise`) per grid point are those
of :mod:`railvib_ros.analysis.statistics`: the mean, the seeds' central interval and the
confidence interval of the mean at the ``confidence`` level, and which Ks3 minimises a metric
beyond the scatter of the paired seeds.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from railvib_ros.analysis.grid import (
    batch_runs, GridTask, input_key, name_list, positive_values, run_grouped,
    run_grouped_on_dask, run_metrics, substeps_for, task_rail_input)
from railvib_ros.analysis.statistics import paired_summary, PointSummary
from railvib_ros.analysis.table import read_table, write_table
from railvib_ros.config import (
    check_keys, config_path, Field, in_range, load_yaml, non_negative, one_of, positive,
    validate)
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.model.parameters import ContactModel, VehicleParameters
from railvib_ros.model.presets import VehicleConfig
from railvib_ros.model.outputs import ModelOutputs
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import trailing_distances_m
from railvib_ros.track.presets import TrackConfig, TrackPreset

__all__ = ['analysis_start_s', 'at_speed', 'DESIGN_FILE', 'DesignDefinition', 'DesignTask',
           'INPUT_COLUMNS', 'load_design', 'METRICS', 'read_design_table', 'run_design',
           'run_design_on_dask', 'run_task', 'summarise', 'TABLE_COLUMNS', 'tasks_of',
           'write_design_table']

DESIGN_FILE = 'design_study.yaml'
INPUT_COLUMNS = ('excitation', 'track_support', 'speed_m_per_s', 'cs3_n_s_per_m',
                 'ks3_n_per_m', 'seed')
_TEXT_COLUMNS = ('excitation', 'track_support')
METRICS = ('hub_accel_rms_m_per_s2', 'hub_accel_peak_m_per_s2', 'dynamic_load_factor',
           'unloading_ratio', 'contact_loss_time_s', 'floor_awk_m_per_s2', 'floor_sperling_wz')
"""Per run, each the worst wheel's (the car floor centre's for the last two)."""
TABLE_COLUMNS = INPUT_COLUMNS + METRICS


def _grid_axis(values: list[float]) -> str | None:
    """The check of a grid's values: numbers > 0, none twice."""
    return positive_values(values) or (
        None if len(set(values)) == len(values) else 'has repeated values')


_SCHEMA: dict[str, Field] = {
    'seed_count': Field(int, in_range(1, 1000)), 'duration_s': Field(float, positive),
    'output_step_s': Field(float, positive), 'analysis_start_s': Field(float, non_negative),
    'confidence': Field(float, lambda v: None if 0 < v < 1 else 'must be in (0, 1)'),
    'equal_within_fraction': Field(float, in_range(0.0, 1.0)),
    'max_layer_compression_m': Field(float, positive),
    'contact_model': Field(str, one_of(*(m.value for m in ContactModel))),
    'cs3_n_s_per_m': Field(list, _grid_axis), 'speeds_m_per_s': Field(list, _grid_axis),
}
_LOG_GRID: dict[str, Field] = {'log_start': Field(float, positive),
                               'log_stop': Field(float, positive),
                               'count': Field(int, in_range(2, 200))}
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
    seed_count: int
    duration_s: float
    output_step_s: float
    analysis_start_s: float
    confidence: float
    equal_within_fraction: float   # effects below this fraction of the best mean are equal
    max_layer_compression_m: float  # the softest buildable layer's static compression
    contact_model: str


def _ks3_grid(source: str, value: Any) -> tuple[float, ...]:
    key = 'ks3_n_per_m'
    if isinstance(value, list):
        return tuple(sorted(validate({key: value}, {key: Field(list, _grid_axis)},
                                     source=source)[key]))
    if not isinstance(value, dict):
        raise ConfigError(f'{source}: {key}: must be a list of numbers > 0 or '
                          '{log_start, log_stop, count}')
    grid = validate(value, _LOG_GRID, source=f'{source}: {key}')
    if grid['log_stop'] <= grid['log_start']:
        raise ConfigError(f'{source}: {key}: the grid is empty or inverted '
                          f'(log_start {grid["log_start"]:g} >= log_stop {grid["log_stop"]:g})')
    return tuple(float(v) for v in np.geomspace(grid['log_start'], grid['log_stop'],
                                                grid['count']))


def load_design(path: Path | str | None = None, **overrides: Any) -> DesignDefinition:
    """Load and validate ``design_study.yaml`` (the package's own unless ``path``); keyword
    ``overrides`` replace keys of the file before validation (the command line's).

    Raises:
        ConfigError: one line naming the file and the key.
    """
    source = Path(path) if path is not None else config_path(DESIGN_FILE)
    data = {**load_yaml(source), **{k: v for k, v in overrides.items() if v is not None}}
    where = str(source)
    check_keys(data, ('vehicle_preset', 'ks3_n_per_m') + tuple(_NAME_LISTS) + tuple(_SCHEMA),
               source=where)
    values = validate({key: data[key] for key in _SCHEMA}, _SCHEMA, source=where)
    for key in ('cs3_n_s_per_m', 'speeds_m_per_s'):
        values[key] = tuple(sorted(values[key]))
    names = {key: name_list(where, key, data[key], what) for key, what in _NAME_LISTS.items()}
    if not isinstance(data['vehicle_preset'], str):
        raise ConfigError(f'{where}: vehicle_preset: must be a preset name')
    return DesignDefinition(
        vehicle_preset=data['vehicle_preset'], ks3_n_per_m=_ks3_grid(where, data['ks3_n_per_m']),
        excitations=names['excitations'], track_supports=names['track_supports'], **values)


@dataclass(frozen=True)
class DesignTask(GridTask):
    """One (excitation, track support, speed, seed, Cs3): every Ks3 of the grid on one rail
    input."""

    track_support: str
    cs3_n_s_per_m: float
    design: DesignDefinition


def at_speed(preset: TrackPreset, speed_m_per_s: float) -> TrackPreset:
    """``preset`` run at another speed: the same wavelengths (a band in Hz is converted at the
    preset's own speed), the same sample rate in time.

    Raises:
        ConfigError: the band is no longer below the Nyquist frequency at this speed.
    """
    from railvib_ros.track.band import check_nyquist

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
            for seed in range(1, design.seed_count + 1):
                for support, on_support in supported.items():
                    for cs3 in design.cs3_n_s_per_m:
                        tasks.append(DesignTask(
                            params=on_support.with_elastic_layer(damping_n_s_per_m=cs3),
                            track_support=support, settings=settings, track=preset,
                            seed=seed, cs3_n_s_per_m=cs3, ks3_n_per_m=design.ks3_n_per_m,
                            duration_s=design.duration_s, design=design))
    return tasks


def analysis_start_s(params: VehicleParameters, track: TrackPreset,
                     design: DesignDefinition) -> float:
    """When the rear axle has left the profile's fade-in (s), not before the design's start."""
    behind = float(trailing_distances_m(params).max())
    return max(design.analysis_start_s, (behind + track.fade_in_length_m) / track.speed_m_per_s)


def _runs(task: DesignTask) -> tuple[float, list[ModelOutputs[np.ndarray]]]:
    """(P0, the outputs of each Ks3): linear contact all at once (run_batch), Hertz contact
    one run after the other (VehicleSimulator)."""
    if task.settings.contact_model is ContactModel.LINEAR:
        return batch_runs(task)
    rail = task_rail_input(task)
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
    start_s = analysis_start_s(task.params, task.track, task.design)
    rows = []
    for ks3, run in zip(task.ks3_n_per_m, runs):
        metrics, comfort = run_metrics(run, start_s=start_s, static_load_n=static_load_n,
                                       step_s=task.settings.output_step_s)
        wheels = metrics.values
        rows.append({
            'excitation': task.track.name, 'track_support': task.track_support,
            'speed_m_per_s': task.track.speed_m_per_s,
            'cs3_n_s_per_m': task.cs3_n_s_per_m, 'ks3_n_per_m': float(ks3), 'seed': task.seed,
            'hub_accel_rms_m_per_s2': float(np.max(wheels['accel_rms_m_per_s2'])),
            # the largest |a| of any wheel: its largest rise or fall
            'hub_accel_peak_m_per_s2': float(max(np.max(wheels['accel_max_m_per_s2']),
                                                 -np.min(wheels['accel_min_m_per_s2']))),
            'dynamic_load_factor': float(np.max(wheels['dynamic_load_factor'])),
            'unloading_ratio': float(np.max(wheels['unloading_ratio'])),
            'contact_loss_time_s': float(np.max(wheels['contact_loss_time_s'])),
            'floor_awk_m_per_s2': float(comfort['iso2631_awk_m_per_s2'][_CENTRE]),
            'floor_sperling_wz': float(comfort['sperling_wz'][_CENTRE])})
    return rows


def _runs_counter(on_runs_done: Callable[[int], None] | None,
                  ) -> Callable[[list[dict[str, Any]]], None] | None:
    """A task's rows -> their run count, for ``on_runs_done``."""
    return None if on_runs_done is None else lambda rows: on_runs_done(len(rows))


def run_design(tasks: Sequence[DesignTask], *, jobs: int = 1,
               on_runs_done: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """All rows of ``tasks`` (in ``jobs`` local processes when > 1, the tasks of one rail
    input in one process), in task order; ``on_runs_done`` gets each task's run count as it
    finishes (a progress bar)."""
    return [row for rows in run_grouped(run_task, tasks, key=input_key, jobs=jobs,
                                        on_done=_runs_counter(on_runs_done)) for row in rows]


def run_design_on_dask(tasks: Sequence[DesignTask], *, scheduler_address: str | None = None,
                       workers: int = 1, on_runs_done: Callable[[int], None] | None = None,
                       on_dashboard: Callable[[str], None] | None = None,
                       connect_timeout_s: float = 10.0) -> list[dict[str, Any]]:
    """All rows of ``tasks`` computed on Dask
    (:func:`railvib_ros.analysis.grid.run_grouped_on_dask`), in task order: the same
    :func:`run_task` runs on the workers, so the rows are those of :func:`run_design`.

    Raises:
        ConfigError: dask.distributed is not installed, or the scheduler is not reachable.
    """
    return [row for rows in run_grouped_on_dask(
        run_task, tasks, key=input_key, scheduler_address=scheduler_address, workers=workers,
        on_done=_runs_counter(on_runs_done), on_dashboard=on_dashboard,
        connect_timeout_s=connect_timeout_s) for row in rows]


def write_design_table(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """The tidy table as CSV (:data:`TABLE_COLUMNS`, one row per run), written whole or not at
    all; every number reads back equal."""
    return write_table(path, TABLE_COLUMNS, rows)


def read_design_table(path: Path) -> list[dict[str, Any]]:
    """Rows of a table written by :func:`write_design_table` (numbers as floats, seed as
    int)."""
    return read_table(path, text_columns=_TEXT_COLUMNS, integer_columns=('seed',))


def summarise(rows: Sequence[dict[str, Any]], metric: str, *, excitation: str,
              track_support: str, speed_m_per_s: float, cs3_n_s_per_m: float,
              confidence: float) -> PointSummary:
    """The seeds' statistics of ``metric`` at each Ks3 of one (excitation, track support,
    speed, Cs3) (:func:`railvib_ros.analysis.statistics.paired_summary`).

    Raises:
        ParameterRangeError: no rows there, or not every Ks3 run with the same seeds.
    """
    chosen = [r for r in rows if r['excitation'] == excitation
              and r['track_support'] == track_support and r['speed_m_per_s'] == speed_m_per_s
              and r['cs3_n_s_per_m'] == cs3_n_s_per_m]
    ks3 = np.array(sorted({r['ks3_n_per_m'] for r in chosen}))
    seeds = sorted({r['seed'] for r in chosen})
    if not chosen or len(chosen) != ks3.size * len(seeds):
        raise ParameterRangeError(
            f'{excitation} on {track_support} at {speed_m_per_s:g} m/s, Cs3 '
            f'{cs3_n_s_per_m:g}: rows missing or not every Ks3 run with the same seeds')
    table = {(r['ks3_n_per_m'], r['seed']): r[metric] for r in chosen}
    return paired_summary(ks3, np.array([[table[k, s] for s in seeds] for k in ks3]),
                          confidence)
