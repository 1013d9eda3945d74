"""Launch the railvib_ros graph on a full ROS 2 install.

Usage: ``ros2 launch railvib_ros railvib.launch.py``.

Nodes, executables and the parameters file come from :mod:`railvib_ros.graph`, the same
description the test harness (:mod:`railvib_ros.graph_runner`) uses.
"""
from __future__ import annotations

from launch import LaunchDescription
from launch_ros.actions import Node

from railvib_ros import graph


def generate_launch_description() -> LaunchDescription:
    """Return one Node action per graph node, all reading ``config/nodes.yaml``."""
    params = str(graph.parameters_file())
    # the recorder runs too: the stream and the simulator wait for it
    full_run = graph.FULL_RUN_PARAMETERS
    return LaunchDescription([
        Node(package=graph.PACKAGE_NAME, executable=spec.executable, name=spec.name,
             parameters=[params] + ([full_run[spec.name]] if spec.name in full_run else []),
             output='screen')
        for spec in graph.NODES.values()
    ])
