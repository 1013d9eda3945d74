"""Running study tasks grouped by rail input (railvib_ros.analysis.grid)."""
from __future__ import annotations

import os

from railvib_ros.analysis.grid import input_groups, run_grouped


def _pid_of(task: tuple[str, int]) -> tuple[str, int, int]:
    return task[0], task[1], os.getpid()


def test_tasks_of_one_input_run_in_one_process_and_come_back_in_task_order():
    tasks = [('b', 1), ('a', 2), ('b', 3), ('c', 4), ('a', 5), ('b', 6)]
    assert input_groups(tasks, lambda task: task[0]) == [[0, 2, 5], [1, 4], [3]]
    seen = []
    results = run_grouped(_pid_of, tasks, key=lambda task: task[0], jobs=2,
                          on_done=seen.append)
    assert [(key, n) for key, n, _ in results] == tasks
    assert sorted(seen) == sorted(results)
    pids = {key: {pid for k, _, pid in results if k == key} for key in 'abc'}
    assert all(len(p) == 1 for p in pids.values())          # one process per input
    assert run_grouped(_pid_of, tasks, key=lambda task: task[0])[0][2] == os.getpid()
