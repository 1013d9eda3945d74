"""The graph as a ROS 2 user drives it, with the real tools (ros2cli, launch, launch_ros built
unchanged from their sources, ../shared/ros2-tools) on the colcon-installed package: ``ros2
launch`` of the installed launch file, ``ros2 param dump`` → ``--params-file`` round trips,
``ros2 param set`` of the live parameters and of wrong values, ``ros2 topic hz``, and ``ros2 run
railvib_ros railvib analyze`` of the bag. Skipped where the tools are not in the workplace."""
from __future__ import annotations

import concurrent.futures
import functools
import os
import re
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest
import yaml

from railvib_ros.protocol import graph
from railvib_ros.analysis.bag import read_step_records
from railvib_ros.harness.graph_runner import allocate_domain_id, graph_environment, wait_until
from railvib_ros.recording import recorded_counts

NODE_NAMES = (graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE)
LAUNCH_TIMEOUT_S = 120.0
STIFFNESS = graph.STIFFNESS_PARAMETER
STOP_RUNS = 20  # repetitions of a Ctrl-C'd run (-m stress)


@dataclass
class Launched:
    """A running ``ros2 launch railvib_ros railvib.launch.py``: its environment, bag, log."""

    process: subprocess.Popen
    env: dict[str, str]
    bag: Path
    log: Path

    def output(self) -> str:
        return self.log.read_text(encoding='utf-8', errors='replace')

    def stop(self, timeout_s: float = 60.0, *, presses: int = 1) -> int:
        """Ctrl-C in the user's terminal, ``presses`` times 50 ms apart: SIGINT to the whole
        process group (every node gets it, and launch forwards another); the exit code of
        ``ros2 launch``."""
        for press in range(presses):
            if self.process.poll() is None:
                os.killpg(self.process.pid, signal.SIGINT)
                time.sleep(0.05)
        return self.process.wait(timeout=timeout_s)

    def assert_stopped_cleanly(self, code: int, nodes: tuple[str, ...] = NODE_NAMES) -> None:
        """Every node of ``nodes`` ended cleanly (launch says so), none died, no traceback, and
        ``ros2 launch`` exited 0 (``code``).

        Or, after all of that, it ended on a second press that came once its event loop had
        ended (every process finished; seen in CI, the nodes closed within the 50 ms between
        presses): launch has put Python's handler back by then, so the press is a
        KeyboardInterrupt in launch itself: exit 2 (ros2cli's answer to one) or, in the
        interpreter's finalisation, death by SIGINT (-2, seen in CI). That is launch's, and
        changes nothing the nodes did."""
        output = self.output()
        assert 'Traceback' not in output and 'process has died' not in output, output[-4000:]
        for name in nodes:
            assert re.search(rf'\[{name}-\d+\]: process has finished cleanly', output), (
                name, output[-4000:])
        assert code in (0, signal.SIGINT, -signal.SIGINT), (code, output[-3000:])


def _launch(ros2_tools, installed_env, domain_id: int, tmp_path: Path, *arguments: str,
            bag: Path | None = None) -> Launched:
    bag = bag or tmp_path / 'bag'
    log = tmp_path / f'launch_{domain_id}.log'
    env = graph_environment(domain_id, base=installed_env)
    with log.open('wb') as stream:
        process = subprocess.Popen(
            [str(ros2_tools.ros2), 'launch', graph.PACKAGE_NAME, 'railvib.launch.py',
             f'bag_path:={bag}', *arguments], env=env, cwd=tmp_path, stdin=subprocess.DEVNULL,
            stdout=stream, stderr=subprocess.STDOUT, start_new_session=True)
    return Launched(process=process, env=env, bag=bag, log=log)


def _wait_recorded(launched: Launched, topics: dict[str, int]) -> None:
    def recorded() -> bool:
        assert launched.process.poll() is None, launched.output()[-4000:]
        counts = recorded_counts(launched.bag) if launched.bag.exists() else {}
        return all(counts.get(topic, 0) >= count for topic, count in topics.items())

    wait_until(recorded, LAUNCH_TIMEOUT_S, poll_s=0.2,
               describe=lambda: f'not recorded {topics}: {launched.output()[-3000:]}')


def _ros2(ros2_tools, env: dict[str, str], *arguments: str, timeout_s: float = 60.0) -> str:
    # --no-daemon: no daemon process outlives the test; discovery is given a few seconds, a
    # node just started up to 30 s to appear
    spin = (['--no-daemon', '--spin-time', '3', '--timeout', '30'] if arguments[0] == 'param'
            else [])
    done = subprocess.run([str(ros2_tools.ros2), *arguments, *spin], env=env,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=timeout_s)
    return done.stdout + done.stderr


@pytest.fixture(scope='module')
def launched(ros2_tools, installed_env, tmp_path_factory) -> Iterator[Launched]:
    """``ros2 launch railvib_ros railvib.launch.py`` with its defaults (a bag path aside),
    recording; stopped by the last test of the module, else at its end."""
    lease = allocate_domain_id()
    try:
        run = _launch(ros2_tools, installed_env, lease.domain_id,
                      tmp_path_factory.mktemp('launch_defaults'))
        try:
            _wait_recorded(run, {graph.STEP_TOPIC: 1000, graph.IRREGULARITY_TOPIC: 100})
            yield run
        finally:
            if run.process.poll() is None:
                os.killpg(run.process.pid, signal.SIGKILL)  # launch and its nodes
    finally:
        lease.release()


@pytest.fixture(scope='module')
def dumps(launched, ros2_tools) -> dict[str, dict]:
    """``ros2 param dump`` of every node of the launched graph, as YAML documents."""
    found = {}
    for name in NODE_NAMES:
        text = _ros2(ros2_tools, launched.env, 'param', 'dump', f'/{name}')
        found[name] = yaml.safe_load(text)
    return found


def test_ros2_launch_starts_every_node(launched):
    output = launched.output()
    for name in NODE_NAMES:
        assert re.search(rf'\[{name}-\d+\]: process started', output), output[-3000:]
    assert 'process has died' not in output, output[-3000:]


def test_ros2_param_dump_lists_every_parameter(dumps):
    for name, document in dumps.items():
        values = document[f'/{name}']['ros__parameters']
        assert 'use_sim_time' in values and len(values) > 5, (name, values)
    simulator = dumps[graph.SIMULATOR_NODE][f'/{graph.SIMULATOR_NODE}']['ros__parameters']
    # the empty lists of nodes.yaml, and the launch file's list from its !!python/tuple file
    assert simulator['wheel_flats'] == [] and simulator['wait_for_nodes'] == [
        f'/{graph.RECORDER_NODE}']


def test_ros2_topic_hz_reads_the_step_rate(launched, ros2_tools):
    process = subprocess.Popen(
        [str(ros2_tools.ros2), 'topic', 'hz', graph.STEP_TOPIC, '--window', '1000'],
        env=launched.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    time.sleep(8.0)
    process.send_signal(signal.SIGINT)
    output = process.communicate(timeout=30.0)[0]
    rates = [float(rate) for rate in re.findall(r'average rate: ([0-9.]+)', output)]
    assert rates, output
    # the simulator steps 1 ms of simulated time per 1 ms of wall time (a real-time loop that
    # catches up after a stall at most max_catch_up_rate x real time); the tool's 1000-message
    # window averages over 1 s, as fast as the tool itself keeps up (a Python subscriber: on
    # a loaded host it reads ~850/s, ~420/s while the VM lost CPU to steal time and the loop
    # skipped deadlines, counted), so the bound is the node's (its catch-up rate) above and a
    # tenth of the step rate below: a stalled or unpaced simulator is far outside either
    catch_up_rate = yaml.safe_load((graph.parameters_file()).read_text())[
        graph.SIMULATOR_NODE]['ros__parameters']['max_catch_up_rate']
    assert 100.0 < np.median(rates) < 1000.0 * catch_up_rate, output


LIVE_SETS = [  # in order per parameter: the first two set Ks3 in turn
    (STIFFNESS, '2.0e8', 'Double value is: 200000000.0'),  # YAML 1.1: a string, taken
    (STIFFNESS, '150000000', 'Double value is: 150000000.0'),  # an integer, taken
    ('elastic_layer_damping_n_s_per_m', '30000.0', 'Double value is: 30000.0'),
    ('stiffness_ramp_s', '0.2', 'Double value is: 0.2'),
]
BAD_SETS = [
    (STIFFNESS, 'abc', f"{STIFFNESS} must be a number, got 'abc'"),
    (STIFFNESS, 'true', f'{STIFFNESS} must be a number, got True'),
    (STIFFNESS, '1.0e12', 'out of range'),
    (STIFFNESS, '1.0e2', 'out of range'),  # in 0.2's range; below the physical preset's
    (STIFFNESS, '.nan', 'out of range'),
    ('pacing', 'lockstep', 'Trying to set a read-only parameter: pacing'),
]


AT_ONCE = 3
"""``ros2`` commands run at once: most of a command's time is its discovery wait, but six
interpreters starting together on a loaded 2-core host took > 60 s for one of them."""


def _at_once(calls: dict[str, Callable[[], None]]) -> None:
    """Run independent checks, each a few ``ros2`` commands, on up to :data:`AT_ONCE` threads;
    every failure is reported, by label."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=min(len(calls), AT_ONCE)) as pool:
        futures = {label: pool.submit(call) for label, call in calls.items()}
    failures = {label: future.exception() for label, future in futures.items()
                if future.exception() is not None}
    assert not failures, '\n'.join(f'{label}: {error}' for label, error in failures.items())


def test_ros2_param_set_of_a_live_parameter_takes(launched, ros2_tools):
    def set_and_get(name: str, text: str, shown: str) -> None:
        output = _ros2(ros2_tools, launched.env, 'param', 'set', f'/{graph.SIMULATOR_NODE}',
                       name, text)
        assert 'Set parameter successful' in output, output
        output = _ros2(ros2_tools, launched.env, 'param', 'get', f'/{graph.SIMULATOR_NODE}',
                       name)
        assert shown in output, output

    def in_turn(sets: list[tuple[str, str, str]]) -> Callable[[], None]:
        return lambda: [set_and_get(*case) for case in sets]

    names = list(dict.fromkeys(name for name, _, _ in LIVE_SETS))
    _at_once({name: in_turn([case for case in LIVE_SETS if case[0] == name])
              for name in names})


@pytest.mark.timeout(300)  # two rounds of `ros2 param set` and `describe` on a loaded host
def test_ros2_param_set_of_a_bad_value_is_refused_with_a_reason(launched, ros2_tools):
    def refused(name: str, text: str, reason: str) -> None:
        output = _ros2(ros2_tools, launched.env, 'param', 'set', f'/{graph.SIMULATOR_NODE}',
                       name, text)
        assert 'Setting parameter failed' in output and reason in output, output
        described = _ros2(ros2_tools, launched.env, 'param', 'describe',
                          f'/{graph.SIMULATOR_NODE}', name)
        # the refused value left the parameter as it was, type included
        assert 'Type: double' in described or name == 'pacing', described
        if name == STIFFNESS:  # the range the user is told is the preset's
            assert 'Min value: 10000000.0' in described, described

    _at_once({f'{name} {text}': functools.partial(refused, name, text, reason)
              for name, text, reason in BAD_SETS})


def test_sigint_ends_the_launch_cleanly_and_railvib_analyze_reads_the_bag(
        launched, ros2_tools, run_command, tmp_path):
    # a live change of its own (the other tests' may have gone to another worker's launch),
    # then the ramp's 0.5 s and more on the record
    output = _ros2(ros2_tools, launched.env, 'param', 'set', f'/{graph.SIMULATOR_NODE}',
                   STIFFNESS, '1.7e8')
    assert 'Set parameter successful' in output, output
    before = recorded_counts(launched.bag)[graph.STEP_TOPIC]
    _wait_recorded(launched, {graph.STEP_TOPIC: before + 1500})
    # an impatient user: Ctrl-C twice (once, a second SIGINT after the spin ended the
    # simulator with a KeyboardInterrupt traceback and ros2 launch with exit 1)
    launched.assert_stopped_cleanly(launched.stop(presses=2))
    assert '[FATAL]' not in launched.output(), launched.output()[-4000:]
    records = read_step_records(launched.bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, len(records.step_index) + 1))
    # the live change is in the record, ramped in from the value before it
    assert 1.7e8 in set(np.unique(records.stiffness_n_per_m)), np.unique(
        records.stiffness_n_per_m)
    report = run_command([str(ros2_tools.ros2), 'run', graph.PACKAGE_NAME, 'railvib',
                          'analyze', str(launched.bag), '--no-figures', '--output-dir',
                          str(tmp_path / 'analysis')], tmp_path, launched.env)
    assert f'{len(records.step_index)} step records' in report, report
    assert (tmp_path / 'analysis' / 'analysis_metrics.csv').is_file()


def test_every_dump_re_used_as_params_file_starts_the_node_with_the_same_values(
        dumps, launched, ros2_tools, installed_env, tmp_path):
    launched.stop()  # (the test before stops it) its bag is closed, its names are free
    files = {}
    for name, document in dumps.items():
        if name == graph.RECORDER_NODE:  # a new bag: the launched one is closed
            document[f'/{name}']['ros__parameters']['bag_path'] = str(tmp_path / 'bag')
        files[name] = tmp_path / f'{name}.yaml'
        files[name].write_text(yaml.safe_dump(document))
    lease = allocate_domain_id()
    processes = []
    try:
        env = graph_environment(lease.domain_id, base=installed_env)
        for name in NODE_NAMES:
            processes.append(subprocess.Popen(
                [str(ros2_tools.ros2), 'run', graph.PACKAGE_NAME, graph.NODES[name].executable,
                 '--ros-args', '--params-file', str(files[name])], env=env,
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                start_new_session=True))
        for name in NODE_NAMES:
            again = yaml.safe_load(_ros2(ros2_tools, env, 'param', 'dump', f'/{name}'))
            assert again == yaml.safe_load(files[name].read_text()), name
    finally:
        for process in processes:  # Ctrl-C in each terminal: ros2 run and its node
            os.killpg(process.pid, signal.SIGINT)
        codes = [process.wait(timeout=30.0) for process in processes]
        lease.release()
    assert codes == [0, 0, 0], [process.stderr.read().decode()[-2000:] for process in processes]


def test_ros2_launch_of_two_vehicles_in_a_namespace_on_sim_time(ros2_tools, installed_env,
                                                                run_command, tmp_path):
    # every node on /clock, published by car 1
    topics = {f'/lt/car{k}{graph.STEP_TOPIC}': 500 for k in (1, 2)}
    lease = allocate_domain_id()
    try:
        run = _launch(ros2_tools, installed_env, lease.domain_id, tmp_path, 'namespace:=lt',
                      'vehicles:=2', 'use_sim_time:=true')
        try:
            _wait_recorded(run, topics)
        finally:
            code = run.stop()
    finally:
        lease.release()
    assert code == 0, run.output()[-3000:]
    for topic in topics:
        records = read_step_records(run.bag, topic=topic)
        np.testing.assert_array_equal(records.step_index,
                                      np.arange(1, len(records.step_index) + 1))
        report = run_command([str(ros2_tools.ros2), 'run', graph.PACKAGE_NAME, 'railvib',
                              'analyze', str(run.bag), '--topic', topic, '--no-figures',
                              '--output-dir', str(tmp_path / 'analysis')], tmp_path, run.env)
        assert f'{len(records.step_index)} step records' in report, report


@pytest.mark.parametrize('run', [pytest.param(run, marks=pytest.mark.stress)
                                 for run in range(STOP_RUNS)])
def test_a_recording_launch_of_impacts_stopped_by_ctrl_c_twice_ends_cleanly(
        run, ros2_tools, installed_env, tmp_path):
    # the stops CI once failed on, repeated (-m stress): the simulator hung after its final
    # status, the recorder after its close, launch reported a node that had just exited as
    # "exit code 255" (CPython gh-87744); 3 of ~84 such stops here under load, 0 of 74 after
    lease = allocate_domain_id()
    try:
        launched = _launch(ros2_tools, installed_env, lease.domain_id, tmp_path, 'impacts:=true')
        try:
            _wait_recorded(launched, {graph.STEP_TOPIC: 2000})
        finally:
            code = launched.stop(presses=2)
    finally:
        lease.release()
    launched.assert_stopped_cleanly(code)
    assert "teardown took over" not in launched.output(), launched.output()[-4000:]


def test_ros2_launch_of_impacts_without_a_recorder_streams_at_the_substep_rate(
        ros2_tools, installed_env, tmp_path):
    # impacts:=true record:=false: the simulator on 10 samples a step (ros2 param get), the
    # stream at 10 kHz in 500-sample messages: 20 a second in real time (ros2 topic hz); the
    # generator runs at most its 0.5 s lead ahead, so the rate is 20/s within the tool's own
    # noise, far below it only if the graph stalled. record:=false once failed in launch_ros
    # (an empty wait_for_nodes list)
    lease = allocate_domain_id()
    try:
        run = _launch(ros2_tools, installed_env, lease.domain_id, tmp_path, 'impacts:=true',
                      'record:=false')
        try:
            output = _ros2(ros2_tools, run.env, 'param', 'get', f'/{graph.SIMULATOR_NODE}',
                           'input_samples_per_step')
            assert 'Integer value is: 10' in output, output + run.output()[-3000:]
            hz = subprocess.Popen(
                [str(ros2_tools.ros2), 'topic', 'hz', graph.IRREGULARITY_TOPIC, '--window',
                 '20'], env=run.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True)
            time.sleep(10.0)
            hz.send_signal(signal.SIGINT)
            rates = [float(rate) for rate in re.findall(r'average rate: ([0-9.]+)',
                                                        hz.communicate(timeout=30.0)[0])]
        finally:
            code = run.stop(presses=2)
    finally:
        lease.release()
    run.assert_stopped_cleanly(code, (graph.SIMULATOR_NODE, graph.TRACK_NODE))
    assert rates and 5.0 < np.median(rates) < 40.0, rates


def test_a_node_that_fails_ends_the_launch_with_exit_code_1(ros2_tools, installed_env,
                                                            tmp_path):
    # a params file with a value out of range for the simulator: it exits 2 at start-up
    params = tmp_path / 'nodes.yaml'
    params.write_text(f'{graph.SIMULATOR_NODE}:\n  ros__parameters:\n    substeps: 1000\n')
    lease = allocate_domain_id()
    try:
        run = _launch(ros2_tools, installed_env, lease.domain_id, tmp_path,
                      f'params_file:={params}')
        code = run.process.wait(timeout=LAUNCH_TIMEOUT_S)
    finally:
        lease.release()
    output = run.output()
    assert code == 1, output[-3000:]
    assert 'Parameter substeps out of range' in output, output[-3000:]
    assert re.search(rf'{graph.SIMULATOR_NODE}-\d+ \(pid \d+\) failed with exit code 2',
                     output), output[-3000:]
    # the others were stopped, the recorder closing its bag
    assert f'closed {run.bag}' in output, output[-3000:]
