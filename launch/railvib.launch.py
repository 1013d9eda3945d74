"""Launch the railvib_ros graph on a full ROS 2 install.

Usage: ``ros2 launch railvib_ros railvib.launch.py [namespace:=car2] [vehicles:=2]
[use_sim_time:=true] [record:=false] [bag_path:=/tmp/run1] [params_file:=my_nodes.yaml]
[car_spacing_m:=25.0]``. Defaults: ``config/launch.yaml``.

A graph with a node missing is no run: when any node exits, the launch shuts the others down
(the recorder closes its bag); a node that failed (exit code not 0) makes ``ros2 launch``
exit 1 with the node and its exit code in the log.

The nodes, their namespaces and overrides come from :func:`railvib_ros.protocol.graph.full_run`,
the description the demo, the benchmarks and the test harness
(:mod:`railvib_ros.harness.graph_runner`) start too.
"""
from __future__ import annotations

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.events.process import ProcessExited
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from railvib_ros.launching import signal_children_without_reaping
from railvib_ros.protocol import graph


def _nodes(context: LaunchContext) -> list[Node]:
    arguments = graph.launch_arguments({
        name: LaunchConfiguration(name).perform(context) for name in graph.LAUNCH_SCHEMA})
    params_file = arguments.pop('params_file') or str(graph.parameters_file())
    return [Node(package=graph.PACKAGE_NAME, executable=graph.NODES[node.name].executable,
                 name=node.name, namespace=node.namespace or None,
                 parameters=[params_file, node.parameters], output='screen',
                 on_exit=_end_of_run)
            for node in graph.full_run(**arguments)]


def _end_of_run(event: ProcessExited, context: LaunchContext) -> list[Shutdown]:
    name = f'{event.process_name} (pid {event.pid})'
    if event.returncode:
        # an error in an event handler is how launch ends a run with exit code 1
        raise RuntimeError(f'{name} failed with exit code {event.returncode}')
    return [Shutdown(reason=f'{name} exited')]


def generate_launch_description() -> LaunchDescription:
    """One argument per :data:`railvib_ros.protocol.graph.LAUNCH_SCHEMA` key, then the run's
    nodes."""
    signal_children_without_reaping()  # else a Ctrl-C can end the run with exit 1 (255)
    defaults = graph.launch_defaults()
    return LaunchDescription([
        DeclareLaunchArgument(name, default_value=_text(defaults[name]),
                              description=spec.description)
        for name, spec in graph.LAUNCH_SCHEMA.items()
    ] + [OpaqueFunction(function=_nodes)])


def _text(value: object) -> str:
    # launch arguments are strings; booleans as YAML writes them
    return str(value).lower() if isinstance(value, bool) else str(value)
