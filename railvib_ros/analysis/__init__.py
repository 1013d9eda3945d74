"""Analysis of model runs and bags: the paper's metrics, ride comfort, the two grid studies,
the dipped-joint checks, figures, reports (pure core, no ROS import).

Typical use::

    from railvib_ros.analysis import build_tasks, load_study, run_sweep, write_metrics_csv

    study = load_study()                                   # config/study.yaml
    tasks = build_tasks(study, load_vehicle_config(), load_track_config())
    write_metrics_csv(Path('sweep_metrics.csv'), run_sweep(tasks, study, jobs=2).rows)

:mod:`metrics` and :mod:`comfort` work on arrays; :mod:`grid` is the engine of both grid
studies (:mod:`study`, the paper's sweep; :mod:`design`, the design study), :mod:`statistics`
their seed statistics and :mod:`table` their one CSV writer; :mod:`bag` reads step records from
rosbag2 bags and :mod:`bag_summary` analyses them per Ks3 segment; :mod:`defect_check` and
:mod:`p2_check` re-run the impact checks; :mod:`figures`, :mod:`report` and
:mod:`design_report` (matplotlib Agg, imported on their own) draw and write the results.
"""
from __future__ import annotations

from railvib_ros.analysis.bag import read_step_records, segments
from railvib_ros.analysis.bag_summary import segment_rows, write_bag_analysis
from railvib_ros.analysis.comfort import comfort_metrics
from railvib_ros.analysis.defect_check import run_defect_check
from railvib_ros.analysis.design import (
    load_design, read_design_table, run_design, run_design_on_dask, summarise, tasks_of,
    write_design_table)
from railvib_ros.analysis.grid import analysis_slice, GridTask, local_cluster
from railvib_ros.analysis.metrics import wheel_metrics, WHEEL_METRICS
from railvib_ros.analysis.p2_check import run_p2, run_p2_check
from railvib_ros.analysis.statistics import minimising_interval, paired_summary
from railvib_ros.analysis.study import (
    build_tasks, load_study, run_sweep, SweepResult, write_metrics_csv)
from railvib_ros.analysis.table import read_table, write_table

__all__ = [
    'analysis_slice', 'build_tasks', 'comfort_metrics', 'GridTask', 'load_design',
    'load_study', 'local_cluster', 'minimising_interval', 'paired_summary', 'read_design_table',
    'read_step_records', 'read_table', 'run_defect_check', 'run_design', 'run_design_on_dask',
    'run_p2', 'run_p2_check', 'run_sweep', 'segment_rows', 'segments', 'summarise',
    'SweepResult', 'tasks_of', 'WHEEL_METRICS', 'wheel_metrics', 'write_bag_analysis',
    'write_design_table', 'write_metrics_csv', 'write_table',
]
