"""package.xml declares, with its rosdep key, every module the package and its tests import.

The keys are those of the ROS rosdep database (rosdistro ``rosdep/base.yaml`` and
``rosdep/python.yaml``; ROS packages by their own name), so that ``rosdep install`` on a full
ROS 2 install brings everything the executables and ``colcon test`` need.
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'rosbags': 'python3-rosbags-pip',
    'ruamel': 'python3-ruamel.yaml', 'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest',
    'flake8': 'python3-flake8', 'pandas': 'python3-pandas',
}
"""Module → rosdep key where they differ; a ROS package's key is its name."""
OPTIONAL = {'threadpoolctl', 'mcap', 'mcap_ros2', 'dask', 'finufft'}
"""Imported only where present (no rosdep key): an ImportError is handled, or the test skips."""
ROS_PACKAGES = {'rclpy', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs', 'rcl_interfaces',
                'builtin_interfaces', 'ament_index_python', 'launch', 'launch_ros',
                'launch_testing', 'diagnostic_msgs'}


def _imported(paths) -> set[str]:
    modules = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                modules.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    return modules - set(sys.stdlib_module_names) - {'railvib_ros', '__future__'}


def _declared(*tags: str) -> set[str]:
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    return {element.text.strip() for tag in tags for element in root.iter(tag)}


def _keys(modules: set[str]) -> set[str]:
    unknown = modules - set(KEYS) - ROS_PACKAGES - OPTIONAL
    assert not unknown, f'no rosdep key known for {sorted(unknown)}: add it to KEYS and ' \
                        'package.xml, or make the import optional'
    return {KEYS.get(module, module) for module in modules - OPTIONAL}


def test_the_package_imports_only_declared_dependencies():
    sources = list((ROOT / 'railvib_ros').rglob('*.py')) + list((ROOT / 'launch').glob('*.py'))
    missing = _keys(_imported(sources)) - _declared('exec_depend', 'depend')
    assert not missing, f'package.xml lacks <exec_depend> {sorted(missing)}'


def test_the_tests_import_only_declared_dependencies():
    modules = _imported((ROOT / 'test').rglob('*.py')) | {'flake8'}  # run as python -m flake8
    missing = _keys(modules) - _declared('exec_depend', 'depend', 'test_depend')
    assert not missing, f'package.xml lacks <test_depend> {sorted(missing)}'


def test_importing_the_core_changes_nothing_process_wide():
    import subprocess

    code = ('import os, railvib_ros.protocol.graph, railvib_ros.model.simulator; '
            'print(os.environ.get("OPENBLAS_NUM_THREADS"))')
    env = {k: v for k, v in __import__('os').environ.items() if not k.endswith('_NUM_THREADS')}
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=env, check=True)
    assert done.stdout.strip() == 'None'
