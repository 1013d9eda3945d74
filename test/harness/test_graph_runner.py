"""railvib_ros.harness.graph_runner: domain leases, environment, executable lookup, process
control."""
from __future__ import annotations

import os
import stat
import sys
import time
from pathlib import Path

import pytest

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import (
    DOMAIN_ID_MAX, DOMAIN_ID_MIN, GraphRunner, allocate_domain_id, graph_environment,
    resolve_command)


def test_two_runners_get_different_domains(tmp_path: Path) -> None:
    with GraphRunner(log_dir=tmp_path / 'a') as first, \
            GraphRunner(log_dir=tmp_path / 'b') as second:
        assert first.domain_id != second.domain_id
        for runner in (first, second):
            assert DOMAIN_ID_MIN <= runner.domain_id <= DOMAIN_ID_MAX
            assert runner.env['ROS_DOMAIN_ID'] == str(runner.domain_id)


def test_released_domain_can_be_leased_again() -> None:
    lease = allocate_domain_id(first=DOMAIN_ID_MAX)
    taken = lease.domain_id
    blocked = allocate_domain_id(first=taken)
    assert blocked.domain_id != taken
    lease.release()
    again = allocate_domain_id(first=taken, reuse_after_s=0.0)
    assert again.domain_id == taken
    for held in (blocked, again):
        held.release()


def test_a_just_released_domain_is_leased_last() -> None:
    # a node killed there may still be in the graph (its DDS lease): the next run goes elsewhere
    lease = allocate_domain_id(first=DOMAIN_ID_MIN + 50)
    taken = lease.domain_id
    lease.release()
    other = allocate_domain_id(first=taken)
    assert other.domain_id != taken
    other.release()


def test_environment_isolates_discovery() -> None:
    env = graph_environment(7, {'ROS_LOCALHOST_ONLY': '1', 'PATH': '/bin'})
    assert env['ROS_DOMAIN_ID'] == '7'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in env and env['PATH'] == '/bin'


def test_resolve_command_prefers_installed_scripts(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    spec = graph.NodeSpec(name='fake', executable='railvib_fake_node', module='railvib.fake')
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert resolve_command(spec) == [sys.executable, '-m', 'railvib.fake']
    script = tmp_path / 'lib' / graph.PACKAGE_NAME / spec.executable
    script.parent.mkdir(parents=True)
    script.write_text('#!/bin/sh\n')
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(['/nonexistent', str(tmp_path)]))
    assert resolve_command(spec) == [str(script)]
    venv_python = graph.NodeSpec(name='py', executable=Path(sys.executable).name, module='x')
    assert Path(resolve_command(venv_python)[0]).parent == Path(sys.prefix) / 'bin'


@pytest.mark.graph
def test_nodes_are_invisible_across_runners(tmp_path: Path) -> None:
    """A node started by one runner is discovered in its domain and not in another's."""
    from railvib_ros.harness.graph_runner import wait_for_node

    with GraphRunner(log_dir=tmp_path / 'a') as owner, \
            GraphRunner(log_dir=tmp_path / 'b') as other:
        owner.start(graph.RECORDER_NODE, parameters={'bag_path': str(tmp_path / 'bag')})
        with pytest.raises(ValueError):
            owner.start(graph.RECORDER_NODE)
        wait_for_node(graph.RECORDER_NODE, context=owner.client_context(), timeout_s=15.0)
        with pytest.raises(TimeoutError):
            wait_for_node(graph.RECORDER_NODE, context=other.client_context(), timeout_s=2.0)
        started = time.monotonic()
        assert owner.stop() == {graph.RECORDER_NODE: 0}
        assert time.monotonic() - started < 5.0
        assert owner.stop() == {graph.RECORDER_NODE: 0}  # idempotent


@pytest.mark.graph
def test_restart_keeps_the_namespace_and_the_first_start_parameters(tmp_path: Path) -> None:
    """A namespaced node restarts in its namespace, with its parameters and the new ones."""
    from railvib_ros.harness.graph_runner import wait_for_node, wait_until

    with GraphRunner(log_dir=tmp_path) as runner:
        runner.start(graph.TRACK_NODE, namespace='/car2',
                     parameters={'seed': 5, 'rate_scale': 1.0})
        key = f'car2/{graph.TRACK_NODE}'
        code, node = runner.restart(key, parameters={'rate_scale': 2.0})
        assert code == 0 and runner.nodes[key] is node
        assert node.namespace == '/car2'
        assert node.parameters == {'seed': 5, 'rate_scale': 2.0}
        wait_for_node(graph.TRACK_NODE, namespace='/car2', context=runner.client_context(),
                      timeout_s=15.0)
        wait_until(lambda: 'seed 5' in node.stderr(), 15.0)   # its start-up line
        assert runner.stop() == {key: 0}
