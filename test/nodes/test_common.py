"""The node wrapper (railvib_ros.nodes.common.run_node): what every node does on failure."""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from railvib_ros.nodes import common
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


def _run_script(source: str, *arguments: str) -> subprocess.CompletedProcess:
    """Run a node script (``python -c``) in a leased ROS domain; its exit code and output."""
    lease = allocate_domain_id()
    try:
        return subprocess.run([sys.executable, '-c', source, *arguments], capture_output=True,
                              text=True, timeout=60, env=graph_environment(lease.domain_id))
    finally:
        lease.release()


@pytest.mark.graph
def test_a_failed_worker_thread_stops_the_node_with_exit_1():
    # a node whose stepping thread died must not stay up looking alive
    done = _run_script(BROKEN_WORKER)
    assert done.returncode == 1, done.stderr
    assert 'worker thread failed, shutting down: the step went wrong' in done.stderr
    assert 'ZeroDivisionError' in done.stderr  # the traceback, for whoever debugs it


SIGNALLED_AGAIN = '''
import os
import signal

import rclpy
from rclpy.node import Node
from railvib_ros.nodes import common

spin = common.spin_until_shutdown


def spin_then_signalled_again(executor):
    rclpy.try_shutdown()  # as rclpy's handler does on the first Ctrl-C: the spin ends
    spin(executor)
    # what Python does with a signal that lands after the spin, wherever the main thread is
    # (launch's forwarded SIGINT, a SIGTERM): runs the Python-level handler there
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.getsignal(signum)(signum, None)
        except KeyboardInterrupt:
            os._exit(3)


common.spin_until_shutdown = spin_then_signalled_again
raise SystemExit(common.run_node(lambda: Node('signalled_again')))
'''


@pytest.mark.graph
def test_a_stop_signal_just_after_the_spin_ends_the_node_cleanly():
    # Ctrl-C to `ros2 launch` reaches each node twice (the terminal's, then launch's): a
    # second SIGINT just after the spin once raised KeyboardInterrupt there (a traceback, exit
    # -2, `ros2 launch` exit 1); rclpy's handler shuts the context down, Python's may not raise
    done = _run_script(SIGNALLED_AGAIN)
    assert done.returncode == 0, done.stderr
    assert 'Traceback' not in done.stderr, done.stderr


HUNG_TEARDOWN = '''
import ctypes
import signal
import sys
import threading
import time

from rclpy.node import Node
from railvib_ros.nodes import common

spin = common.spin_until_shutdown


class HungAtTheEnd(Node):
    def destroy_node(self):
        if sys.argv[1] == 'holding the GIL':  # a C call that never lets go of it
            ctypes.PyDLL(None).sleep(60)
        threading.Event().wait()  # the middleware's goodbye never returns


def stopped_at_once(executor):
    signal.raise_signal(signal.SIGINT)  # Ctrl-C
    spin(executor)
    print(f'spin ended at {time.monotonic()}', file=sys.stderr, flush=True)


common.spin_until_shutdown = stopped_at_once
raise SystemExit(common.run_node(lambda: HungAtTheEnd('hung_at_the_end')))
'''


@pytest.mark.graph
def test_a_teardown_that_hangs_after_close_still_ends_the_node_with_its_exit_code():
    # seen once in CI: the simulator hung after its final status, SIGTERM did nothing and
    # `ros2 launch` escalated to SIGKILL (exit 1). What is left after close() is bounded
    done, took_s = _teardown_of(HUNG_TEARDOWN, 'releasing the GIL')
    assert done.returncode == 0, done.stderr
    assert common.TEARDOWN_TIMEOUT_S <= took_s < 30.0, took_s
    assert "[hung_at_the_end]: the middleware's teardown took over" in done.stderr, done.stderr
    assert 'in destroy_node' in done.stderr, done.stderr  # where it hung, for whoever debugs


@pytest.mark.graph
def test_a_teardown_stuck_holding_the_interpreter_is_ended_from_c_with_exit_1():
    # no Python thread can run then (seen: the recorder hung after its close and nothing in it
    # ran for 15 s, until launch's SIGKILL): a hang, with every thread's stack
    done, took_s = _teardown_of(HUNG_TEARDOWN, 'holding the GIL')
    assert done.returncode == 1, done.stderr
    assert common.TEARDOWN_STUCK_S <= took_s < 30.0, took_s
    assert 'Timeout (0:00:03)!' in done.stderr and 'in destroy_node' in done.stderr, done.stderr


def _teardown_of(source: str, *arguments: str) -> tuple[subprocess.CompletedProcess, float]:
    """Run a node script that prints when its spin ended; its result and the time (s) from
    then to its exit (CLOCK_MONOTONIC is the machine's, shared by the processes)."""
    done = _run_script(source, *arguments)
    exited_s = time.monotonic()
    ended = re.search(r'spin ended at ([0-9.]+)', done.stderr)
    assert ended, done.stderr
    return done, exited_s - float(ended.group(1))


FROZEN_AT_THE_SPIN = '''
import gc
import os

from rclpy.node import Node
from railvib_ros.nodes import common

common.spin_until_shutdown = lambda executor: os._exit(0 if gc.get_freeze_count() > 20000 else 4)
raise SystemExit(common.run_node(lambda: Node('frozen')))
'''


@pytest.mark.graph
def test_what_start_up_made_is_frozen_out_of_the_collector_before_the_spin():
    # a full collection over start-up's ~85 000 objects took 20-60 ms with every thread
    # stopped: the real-time loop's lateness p99 was 21-29 ms with Hertz contact (numba's
    # objects), 0.7-2.1 ms with them frozen (benchmarks/bench_graph.py --cases rt-impacts)
    done = _run_script(FROZEN_AT_THE_SPIN)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize('text, message', [
    (None, '--params-file /nonexistent/nodes.yaml: cannot read: No such file or directory'),
    ('vehicle_simulator:\n  ros__parameters:\n    pacing: [\n', 'not valid YAML at line 4'),
    ('vehicle_simulator:\n  - 1\n', 'expected a mapping of node names'),
])
def test_a_bad_params_file_is_one_line_and_exit_2(start_up, tmp_path, text, message):
    # run_node in the test process (rcl reads the file in rclpy.init); the executable:
    # test_a_bad_params_file_ends_the_process_with_one_line_and_exit_2
    path = Path('/nonexistent/nodes.yaml') if text is None else tmp_path / 'nodes.yaml'
    if text is not None:
        path.write_text(text)
    code, lines = start_up(graph.SIMULATOR_NODE, arguments=['--ros-args', '--params-file',
                                                            str(path)])
    assert code == 2
    assert len(lines) == 1 and message in lines[0], lines


@pytest.mark.graph
def test_a_bad_params_file_ends_the_process_with_one_line_and_exit_2(tmp_path):
    # what rcl writes beside its error is held back in the process too: one line on stderr
    path = tmp_path / 'nodes.yaml'
    path.write_text('vehicle_simulator:\n  ros__parameters:\n    pacing: [\n')
    lease = allocate_domain_id()
    try:
        command = resolve_command(graph.NODES[graph.SIMULATOR_NODE])
        done = subprocess.run(command + ['--ros-args', '--params-file', str(path)],
                              capture_output=True, text=True, timeout=60,
                              env=graph_environment(lease.domain_id))
    finally:
        lease.release()
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and 'not valid YAML at line 4' in lines[0], lines
    assert lines[0].startswith('vehicle_simulator: error: --params-file '), lines


def test_a_params_file_as_launch_ros_writes_it_is_read_by_rcl(start_up, tmp_path):
    # launch_ros dumps list parameters as Python tuples: rcl reads them, so must the node (the
    # value out of range shows that the file was read and its values reached the node)
    path = tmp_path / 'launch_params.yaml'
    path.write_text('/**:\n  ros__parameters:\n    wait_for_nodes: !!python/tuple\n'
                    '    - /bag_recorder\n    substeps: 1000\n')
    code, lines = start_up(graph.SIMULATOR_NODE, arguments=['--ros-args', '--params-file',
                                                            str(path)])
    assert code == 2
    (line,) = lines
    assert line.startswith('vehicle_simulator: error: vehicle_simulator: parameter substeps: ')
    assert 'out of range' in line and '1000' in line


def test_a_config_dir_that_does_not_exist_is_refused(start_up):
    code, lines = start_up(graph.SIMULATOR_NODE, arguments=[],
                           RAILVIB_CONFIG_DIR='/nonexistent')
    assert code == 2
    assert lines == ['vehicle_simulator: error: RAILVIB_CONFIG_DIR=/nonexistent: '
                     'not a directory']


def test_a_timer_callback_cut_by_the_shutdown_is_quiet_and_a_live_one_is_not():
    # a graph query of a timer callback can fail on the context going down before rclpy's
    # signal thread has finished the shutdown (seen under load: a fatal line and a traceback at
    # a clean stop)
    from types import SimpleNamespace

    from railvib_ros.nodes.common import quiet_at_shutdown, SHUTDOWN_GRACE_S

    def cut() -> None:
        raise RuntimeError('rcl context is invalid')

    def context_going_down_after(delay_s: float) -> SimpleNamespace:
        down_at_s = time.monotonic() + delay_s
        return SimpleNamespace(ok=lambda: time.monotonic() < down_at_s)

    stopping = SimpleNamespace(context=context_going_down_after(0.0))
    quiet_at_shutdown(stopping, cut)()              # swallowed: the shutdown
    shutting = SimpleNamespace(context=context_going_down_after(SHUTDOWN_GRACE_S / 4))
    quiet_at_shutdown(shutting, cut)()              # swallowed: the signal came first
    running = SimpleNamespace(context=context_going_down_after(float('inf')))
    started_s = time.monotonic()
    with pytest.raises(RuntimeError):
        quiet_at_shutdown(running, cut)()
    assert time.monotonic() - started_s >= SHUTDOWN_GRACE_S


def test_a_publish_the_middleware_refuses_is_counted_and_warned_the_node_goes_on():
    # after a reader's kill -9 a reliable Fast DDS writer can fail ("cannot publish data",
    # seen under load: the simulator's worker died with exit 1); once the shutdown began the
    # error is the shutdown's
    from types import SimpleNamespace

    from railvib_ros.nodes.common import RefusedPublishes

    warnings: list[str] = []

    class Running:  # what of a node RefusedPublishes uses (weak references to it too)
        context = SimpleNamespace(ok=lambda: True)

        def get_logger(self) -> SimpleNamespace:
            return SimpleNamespace(warning=warnings.append)

    refused = RefusedPublishes(Running())
    error = RuntimeError('Failed to publish: cannot publish data, at rmw_publish.cpp:120')
    refused.add(error, 'step 7')
    refused.add(error, 'step 8')
    assert refused.count == 2
    assert len(warnings) == 1 and 'refused to publish step 7 (1 so far' in warnings[0]
    stopping = RefusedPublishes(SimpleNamespace(context=SimpleNamespace(ok=lambda: False)))
    with pytest.raises(RuntimeError, match='cannot publish data'):
        stopping.add(error, 'step 9')
    assert stopping.count == 0
