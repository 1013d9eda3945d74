"""The layers' import rules, read from the source (every import, also inside functions).

- the core (model, track, analysis, recording and the root modules), the graph protocol and
  the nodes' runtime import no ROS package: they run and are tested without a ROS install;
- a command (cli/) imports no node and no other command (cli/main, the dispatcher, and
  cli/common, their shared parsing, excepted);
- the model imports no analysis;
- only commands, tests and benchmarks import the process harness (harness/).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'railvib_ros'
ROS_PACKAGES = frozenset({
    'rclpy', 'rcl_interfaces', 'std_msgs', 'geometry_msgs', 'builtin_interfaces',
    'rosgraph_msgs', 'diagnostic_msgs', 'launch', 'launch_ros', 'launch_testing', 'ros2cli'})
ROS_FREE = ('model', 'track', 'analysis', 'recording', 'protocol', 'runtime')


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, by absolute name."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.add(node.module)
            # `from railvib_ros.cli import analyze` imports the module railvib_ros.cli.analyze
            found.update(f'{node.module}.{alias.name}' for alias in node.names
                         if node.module.startswith('railvib_ros'))
    return found


MODULES = {_module_name(path): _imports(path) for path in sorted(PACKAGE.rglob('*.py'))}


def _layer(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and (PACKAGE / parts[1]).is_dir()) \
        else 'root'


def _violations(rule) -> list[str]:
    return sorted(f'{module} imports {imported}' for module, imports in MODULES.items()
                  for imported in imports if rule(module, imported))


def _is_package_module(name: str) -> bool:
    return name.startswith('railvib_ros.') and (
        (PACKAGE.parent / (name.replace('.', '/') + '.py')).exists()
        or (PACKAGE.parent / name.replace('.', '/')).is_dir())


def test_the_modules_are_found():
    assert {'railvib_ros.model.simulator', 'railvib_ros.runtime.simulator',
            'railvib_ros.nodes.vehicle_simulator', 'railvib_ros.cli.main'} <= set(MODULES)


@pytest.mark.parametrize('rule, holds', [
    ('the core, the protocol and the runtime import no ROS package',
     lambda module, imported: _layer(module) in ROS_FREE + ('root',)
     and imported.split('.')[0] in ROS_PACKAGES),
    ('a command imports no node and no other command',
     lambda module, imported: _layer(module) == 'cli'
     and module not in ('railvib_ros.cli.main', 'railvib_ros.cli.common')
     and _is_package_module(imported)
     and (imported.startswith('railvib_ros.nodes')
          or (imported.startswith('railvib_ros.cli.') and imported != module
              and imported != 'railvib_ros.cli.common'))),
    ('the model imports no analysis',
     lambda module, imported: _layer(module) == 'model'
     and imported.startswith('railvib_ros.analysis')),
    ('only commands import the harness',
     lambda module, imported: imported.startswith('railvib_ros.harness')
     and _layer(module) not in ('cli', 'harness')),
])
def test_import_rule(rule, holds):
    assert _violations(holds) == [], rule
