"""The node wrapper (railvib_ros.nodes.common.run_node): what every node does on failure."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import allocate_domain_id, graph_environment, resolve_command

BROKEN_WORKER = '''
import threading
from rclpy.node import Node
from railvib_ros.nodes.common import run_node, run_until_shutdown


class Broken(Node):
    def __init__(self):
        super().__init__('broken_worker')
        threading.Thread(target=run_until_shutdown, args=(self, self._work), daemon=True).start()

    def _work(self):
        raise ZeroDivisionError('the step went wrong')


raise SystemExit(run_node(Broken))
'''


def test_a_failed_worker_thread_stops_the_node_with_exit_1():
    # a node whose stepping thread died must not stay up looking alive
    lease = allocate_domain_id()
    try:
        done = subprocess.run([sys.executable, '-c', BROKEN_WORKER], capture_output=True,
                              text=True, timeout=60, env=graph_environment(lease.domain_id))
    finally:
        lease.release()
    assert done.returncode == 1, done.stderr
    assert 'worker thread failed, shutting down: the step went wrong' in done.stderr
    assert 'ZeroDivisionError' in done.stderr  # the traceback, for whoever debugs it


@pytest.mark.parametrize('text, message', [
    (None, '--params-file /nonexistent/nodes.yaml: No such file or directory'),
    ('vehicle_simulator:\n  ros__parameters:\n    pacing: [\n', 'not YAML (line 4)'),
    ('vehicle_simulator:\n  - 1\n', 'expected a mapping of node names'),
])
def test_a_bad_params_file_is_one_line_and_exit_2(tmp_path, text, message):
    path = Path('/nonexistent/nodes.yaml') if text is None else tmp_path / 'nodes.yaml'
    if text is not None:
        path.write_text(text)
    done = _run_node(['--ros-args', '--params-file', str(path)])
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_a_params_file_as_launch_ros_writes_it_is_read_by_rcl(tmp_path):
    # launch_ros dumps list parameters as Python tuples: rcl reads them, so must the node (the
    # value out of range shows that the file was read and its values reached the node)
    path = tmp_path / 'launch_params.yaml'
    path.write_text('/**:\n  ros__parameters:\n    wait_for_nodes: !!python/tuple\n'
                    '    - /bag_recorder\n    substeps: 1000\n')
    done = _run_node(['--ros-args', '--params-file', str(path)])
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith('vehicle_simulator: error: vehicle_simulator: parameter substeps: ')
    assert 'out of range' in line and '1000' in line


def test_a_config_dir_that_does_not_exist_is_refused():
    done = _run_node([], RAILVIB_CONFIG_DIR='/nonexistent')
    assert done.returncode == 2
    assert done.stderr.strip() == ('vehicle_simulator: error: RAILVIB_CONFIG_DIR=/nonexistent: '
                                   'not a directory')


def _run_node(arguments, **environment):
    """Run the simulator executable in its own domain; return the finished process."""
    lease = allocate_domain_id()
    try:
        command = resolve_command(graph.NODES[graph.SIMULATOR_NODE])
        return subprocess.run(command + arguments, capture_output=True, text=True, timeout=60,
                              env={**graph_environment(lease.domain_id), **environment})
    finally:
        lease.release()
