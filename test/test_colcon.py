"""The full-install path: ``colcon build`` of the package in a scratch workspace, ``colcon
test``, and the graph's executables started from the install tree (``. install/setup.sh``), as
a ROS 2 user runs them after ``rosdep install``. colcon comes from PyPI (requirements.txt);
without it the tests skip."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from railvib_ros.protocol import graph
from railvib_ros.analysis.bag import read_step_records
from railvib_ros.harness.graph_runner import allocate_domain_id, graph_environment, wait_until
from railvib_ros.recording import recorded_counts

ROOT = Path(__file__).resolve().parents[1]


def test_the_install_tree_has_executables_config_and_launch_file(workspace):
    prefix = workspace / 'install' / graph.PACKAGE_NAME
    for spec in graph.NODES.values():
        assert os.access(prefix / 'lib' / graph.PACKAGE_NAME / spec.executable, os.X_OK)
    share = prefix / 'share' / graph.PACKAGE_NAME
    assert sorted(p.name for p in (share / 'config').glob('*.yaml')) == sorted(
        p.name for p in (ROOT / 'config').glob('*.yaml'))
    assert (share / 'launch' / 'railvib.launch.py').is_file()
    assert (share / 'package.xml').read_text() == (ROOT / 'package.xml').read_text()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / graph.PACKAGE_NAME).is_file()


def test_the_installed_package_and_its_config_are_imported(workspace, installed_env,
                                                           run_command):
    output = run_command([sys.executable, '-c', 'import railvib_ros.config as c; '
                          'print(c.__file__); print(c.config_dir())'], workspace, installed_env)
    module, config = output.split()
    install = workspace / 'install'
    assert Path(module).is_relative_to(install) and Path(config).is_relative_to(install)


# what `colcon test` runs here: the launch test and a few quick tests of the installed package
# (config found in its share directory, the graph description); the whole suite runs in the
# venv, not a second time under colcon
COLCON_TESTS = ('test/test_railvib_launch.py', 'test/test_config.py',
                'test/protocol/test_graph.py')


def test_colcon_test_passes_under_the_ros_install_pytest(workspace, installed_env, ros2_tools,
                                                         run_command):
    # as on a ROS 2 Kilted install: colcon test under pytest 7.4.4 with launch_testing's plugin,
    # so the launch test in the ROS convention (test/test_railvib_launch.py) runs on the
    # install tree; a smoke test of the install, not the suite again
    lease = allocate_domain_id()
    try:
        env = graph_environment(lease.domain_id, base=installed_env)
        run_command([str(ros2_tools.launch_testing_colcon), 'test', '--pytest-args', '-q',
                     '-p', 'no:cacheprovider', *COLCON_TESTS], workspace, env)
    finally:
        lease.release()
    summary = run_command([str(ros2_tools.launch_testing_colcon), 'test-result', '--verbose'],
                          workspace, installed_env)
    assert ' 0 errors, 0 failures' in summary and 'Summary: 0 tests' not in summary, summary
    report = (workspace / 'build' / graph.PACKAGE_NAME / 'pytest.xml').read_text()
    # the launch test ran (one item under launch_testing's plugin), not skipped, and the
    # quick tests beside it ran from the source copy against the installed package
    assert 'test_railvib_launch' in report and 'skipped' not in report.split(
        'test_railvib_launch')[1].split('</testcase>')[0], report[-3000:]
    for path in COLCON_TESTS[1:]:
        assert Path(path).stem in report, (path, report[-3000:])


def test_the_suite_collects_under_the_ros_install_pytest(ros2_tools, run_command):
    # pytest 7.4.4 (Ubuntu 24.04's, a ROS 2 Kilted install's) with launch_testing's plugin
    output = run_command([str(ros2_tools.launch_testing_python), '-m', 'pytest',
                          '--collect-only', '-q', '-p', 'no:cacheprovider'], ROOT,
                         dict(os.environ))
    # the summary line, which names collection errors ('…, 2 errors in …') if there are any;
    # the stress repetitions are collected and left out (conftest.py)
    summary = output.strip().splitlines()[-1]
    assert re.fullmatch(r'\d+/\d+ tests collected \(\d+ deselected\) in [\d.]+s', summary), \
        output[-3000:]


def test_the_installed_executables_run_the_graph(workspace, installed_env, tmp_path):
    prefix = workspace / 'install' / graph.PACKAGE_NAME
    params = prefix / 'share' / graph.PACKAGE_NAME / 'config' / graph.PARAMETERS_FILE
    bag = tmp_path / 'bag'
    lease = allocate_domain_id()
    processes = []
    try:
        env = graph_environment(lease.domain_id, base=installed_env)
        for node in graph.full_run(bag_path=str(bag)):
            overrides = {'duration_s': 1.0} if node.name == graph.TRACK_NODE else {}
            argv = [str(prefix / 'lib' / graph.PACKAGE_NAME / graph.NODES[node.name].executable),
                    '--ros-args', '--params-file', str(params)]
            for name, value in {**node.parameters, **overrides}.items():
                argv += ['-p', f'{name}:={json.dumps(value)}']
            processes.append(subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL,
                                              stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE))

        def recorded() -> bool:
            assert all(p.poll() is None for p in processes), [
                p.stderr.read().decode()[-2000:] for p in processes if p.poll() is not None]
            return recorded_counts(bag).get(graph.STEP_TOPIC, 0) >= 900

        wait_until(recorded, 60.0, poll_s=0.1,
                   describe=lambda: 'no steps recorded from the install tree')
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGINT)
            process.wait(timeout=30.0)
        lease.release()
    assert [p.returncode for p in processes] == [0, 0, 0], [
        p.stderr.read().decode()[-2000:] for p in processes]
    records = read_step_records(bag)
    np.testing.assert_array_equal(records.step_index, np.arange(1, len(records.step_index) + 1))
