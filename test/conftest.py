"""Shared pytest fixtures: isolated ROS 2 graphs of node processes
(railvib_ros.harness.graph_runner)."""
from __future__ import annotations

import os
import shutil
import signal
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

# A shell starts a background job (`cmd &`) with SIGINT and SIGQUIT ignored, and an ignored
# signal stays ignored across exec: `ros2 launch` and `ros2 run` started by the tests would then
# not stop on the Ctrl-C the tests send them. The tests' processes get the default disposition.
for _signal in (signal.SIGINT, signal.SIGQUIT):
    if signal.getsignal(_signal) is signal.SIG_IGN:
        signal.signal(_signal, signal.default_int_handler if _signal is signal.SIGINT
                      else signal.SIG_DFL)

# The ``graph`` marker (setup.cfg) goes by what a test uses: a fixture that starts processes or
# joins DDS, or the mark on the test itself (a test that starts its own GraphRunner or process).
# ``-m "not graph"`` is then every pure test, wherever it lives.
GRAPH_FIXTURES = frozenset({
    'graph_runner', 'ros_node', 'probe',               # node processes in a leased domain
    'workspace', 'installed_env', 'ros2_tools',        # colcon, the install tree, ros2 tools
})


def is_graph_test(item: pytest.Item) -> bool:
    """Whether ``item`` starts processes (node executables over DDS, colcon, the demo)."""
    return (item.get_closest_marker('graph') is not None
            or not GRAPH_FIXTURES.isdisjoint(getattr(item, 'fixturenames', ())))


# the tests on the colcon workspace and the installed package (its session fixtures)
_INSTALL_FIXTURES = frozenset({'workspace', 'installed_env', 'ros2_tools'})


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist reads the groups
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the process-starting tests ``graph``; leave out the ``stress`` repetitions unless
    the ``-m`` expression names them (``-m stress``: only them).

    Under pytest-xdist (``scripts/test.sh``: ``-n 2 --dist loadgroup``) the graph tests run in
    two groups, one worker each, one test at a time: the ones on the colcon install (built once
    per session) and the node graphs; the pure tests fill the gaps on both workers.
    """
    for item in items:
        if is_graph_test(item) and item.get_closest_marker('graph') is None:
            item.add_marker(pytest.mark.graph)
        if item.get_closest_marker('graph') is not None:
            install = not _INSTALL_FIXTURES.isdisjoint(getattr(item, 'fixturenames', ()))
            item.add_marker(pytest.mark.xdist_group('install' if install else 'nodes'))
    if 'stress' in (config.getoption('markexpr', '') or ''):
        return
    stress = [item for item in items if item.get_closest_marker('stress') is not None]
    if stress:
        config.hook.pytest_deselected(items=stress)
        items[:] = [item for item in items if item.get_closest_marker('stress') is None]


COLCON_BUILD_S = 360.0
"""Added to the per-test timeout (setup.cfg) of the first test on the colcon workspace: its
setup builds the package (~1-2 min here, more on a loaded host)."""
_BUILT: list[Path] = []  # the workspace, once built


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    """The test that builds the colcon workspace gets the build's time on top of its own
    (before pytest-timeout reads the marker)."""
    if ('workspace' in getattr(item, 'fixturenames', ()) and not _BUILT
            and item.get_closest_marker('timeout') is None):
        try:
            timeout_s = float(item.config.getini('timeout') or 0.0)
        except ValueError:  # pytest-timeout is not installed
            timeout_s = 0.0
        if timeout_s > 0.0:
            item.add_marker(pytest.mark.timeout(timeout_s + COLCON_BUILD_S))
    yield


LOG_TAIL_CHARS = 3000


def _node_logs(item: pytest.Item) -> list[Path]:
    """The log files of the nodes a test ran: its GraphRunners' (under its ``tmp_path``, or
    the ``graph_runner`` fixture's log_dir) and a launched graph's output."""
    funcargs = getattr(item, 'funcargs', {})
    found: list[Path] = []
    runner = funcargs.get('graph_runner')
    if isinstance(runner, GraphRunner) and runner.log_dir.is_dir():
        found += sorted(runner.log_dir.glob('*.stderr'))
    tmp_path = funcargs.get('tmp_path')
    if isinstance(tmp_path, Path) and tmp_path.is_dir():
        found += sorted(p for p in tmp_path.rglob('*.stderr') if p not in found)
        found += sorted(tmp_path.glob('launch_*.log'))
    launched = funcargs.get('launched')
    log = getattr(launched, 'log', None)
    if isinstance(log, Path) and log.is_file() and log not in found:
        found.append(log)
    return found


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """A failed graph test (a timeout too: pytest-timeout fails it) shows the tail of every
    node log it made (CI keeps nothing else)."""
    outcome = yield
    report = outcome.get_result()
    if not report.failed:
        return
    for path in _node_logs(item):
        text = path.read_text(encoding='utf-8', errors='replace')[-LOG_TAIL_CHARS:]
        report.sections.append((f'node log {path.parent.name}/{path.name}', text or '(empty)'))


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
    _BUILT.append(workspace)
    return workspace


@pytest.fixture(scope='session')
def installed_env(workspace) -> dict[str, str]:
    """The environment after ``. install/setup.sh`` (what a user's shell has)."""
    output = _run_command(['sh', '-c', '. install/setup.sh && env -0'], workspace, build_env())
    return dict(item.split('=', 1) for item in output.split('\0') if '=' in item)
