"""Shared pytest fixtures: isolated ROS 2 graphs of node processes
(railvib_ros.harness.graph_runner)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import pytest

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import CLIENT_NODE, GraphRunner
from railvib_ros.threads import limit_blas_threads

limit_blas_threads()  # as the nodes and the commands run the model

# tests that start processes (node executables over DDS, colcon, the demo): marked ``graph``
_GRAPH_FILES = ('test_colcon.py', 'test_demo.py', 'test_ros2_tools.py', 'test_railvib_launch.py')


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the process-starting tests ``graph`` (``-m "not graph"``: the offline part)."""
    for item in items:
        path = Path(str(item.fspath))
        if ('nodes' in path.parts or path.name in _GRAPH_FILES
                or 'graph_runner' in getattr(item, 'fixturenames', ())):
            item.add_marker(pytest.mark.graph)


LOG_TAIL_CHARS = 3000


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """A failed graph test shows the tail of every node's stderr (CI keeps nothing else)."""
    outcome = yield
    report = outcome.get_result()
    runner = getattr(item, 'funcargs', {}).get('graph_runner')
    if report.failed and isinstance(runner, GraphRunner) and runner.log_dir.is_dir():
        for path in sorted(runner.log_dir.glob('*.stderr')):
            text = path.read_text(encoding='utf-8', errors='replace')[-LOG_TAIL_CHARS:]
            report.sections.append((f'node log {path.name}', text or '(empty)'))


@pytest.fixture
def graph_runner(tmp_path: Path) -> Iterator[GraphRunner]:
    """A GraphRunner in its own ROS domain, logs under ``tmp_path/logs``; closed afterwards."""
    runner = GraphRunner(log_dir=tmp_path / 'logs')
    try:
        yield runner
    finally:
        runner.close()


@pytest.fixture
def ros_node(graph_runner: GraphRunner) -> Iterator[object]:
    """An rclpy node of the test process in ``graph_runner``'s domain."""
    import rclpy

    from railvib_ros.nodes.readiness import ReadinessReporter

    node = rclpy.create_node(CLIENT_NODE, context=graph_runner.client_context())
    ReadinessReporter(node)  # a generator started with wait_for_nodes [CLIENT_NODE] waits for it
    try:
        yield node
    finally:
        node.destroy_node()


ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NOT_SOURCES = shutil.ignore_patterns('.venv*', '.git', 'build', 'install', 'log', 'out',
                                     '__pycache__', '*.egg-info', '.pytest_cache')


def ros2_tools_dir() -> Path | None:
    """The real ROS 2 tools (ros2cli, launch, launch_testing wheels; scripts/bootstrap.sh
    installs them): ``$RAILVIB_ROS2_TOOLS``, else ``../shared/ros2-tools`` beside the clone."""
    path = Path(os.environ.get('RAILVIB_ROS2_TOOLS', ROOT.parent / 'shared' / 'ros2-tools'))
    return path if (path / 'install.sh').is_file() else None


NO_ROS2_TOOLS = ('the real ROS 2 tools are not here (../shared/ros2-tools or '
                 '$RAILVIB_ROS2_TOOLS): ros2cli, launch and launch_testing are not on PyPI')


@dataclass(frozen=True)
class Ros2Tools:
    """The user's tools, installed by scripts/bootstrap.sh --launch-testing: ``ros2`` in this
    venv; colcon and python of .venv-launch-testing (pytest 7.4.4 with launch_testing)."""

    ros2: Path
    launch_testing_python: Path
    launch_testing_colcon: Path


@pytest.fixture(scope='session')
def ros2_tools() -> Ros2Tools:
    """The real ROS 2 tools; the test is skipped where they are not in the workplace."""
    if ros2_tools_dir() is None:
        pytest.skip(NO_ROS2_TOOLS)
    tools = Ros2Tools(ros2=BIN / 'ros2',
                      launch_testing_python=ROOT / '.venv-launch-testing' / 'bin' / 'python',
                      launch_testing_colcon=ROOT / '.venv-launch-testing' / 'bin' / 'colcon')
    missing = [str(path) for path in vars(tools).values() if not os.access(path, os.X_OK)]
    assert not missing, f'run scripts/bootstrap.sh --launch-testing: no {", ".join(missing)}'
    return tools


def _run_command(argv: list[str], cwd: Path, env: dict[str, str], *,
                 timeout_s: float = 900.0) -> str:
    """Run ``argv`` to the end; its stdout, or a failed assertion with the tail of both."""
    result = subprocess.run(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                            capture_output=True, text=True, timeout=timeout_s)
    assert result.returncode == 0, f'{argv}: {result.stdout[-3000:]}{result.stderr[-3000:]}'
    return result.stdout


@pytest.fixture(scope='session')
def run_command():
    """``run_command(argv, cwd, env, timeout_s=900)``: stdout of a command that must pass."""
    return _run_command


def build_env() -> dict[str, str]:
    """The environment colcon builds in: this venv first on PATH, no other install."""
    env = dict(os.environ, PATH=f'{BIN}{os.pathsep}{os.environ["PATH"]}')
    env.pop('AMENT_PREFIX_PATH', None)
    return env


@pytest.fixture(scope='session')
def workspace(tmp_path_factory) -> Path:
    """A colcon workspace with this package in src/, built (copy install); skipped without
    colcon."""
    colcon = shutil.which('colcon', path=str(BIN))
    if colcon is None:
        pytest.skip('colcon is not installed')
    workspace = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(ROOT, workspace / 'src' / graph.PACKAGE_NAME, ignore=NOT_SOURCES)
    _run_command([colcon, 'build'], workspace, build_env())
    return workspace


@pytest.fixture(scope='session')
def installed_env(workspace) -> dict[str, str]:
    """The environment after ``. install/setup.sh`` (what a user's shell has)."""
    output = _run_command(['sh', '-c', '. install/setup.sh && env -0'], workspace, build_env())
    return dict(item.split('=', 1) for item in output.split('\0') if '=' in item)
