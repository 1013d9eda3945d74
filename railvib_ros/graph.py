"""The one description of the railvib_ros ROS 2 graph: nodes, executables, topics, layouts.

The launch file (``launch/railvib.launch.py``), the demo runner and the test harness
(:mod:`railvib_ros.graph_runner`) all read this module, so node names, executables, the
parameters file and topic names cannot drift apart. It imports no ROS package (QoS profiles
are in :mod:`railvib_ros.nodes.common`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from railvib_ros.config import config_path, PACKAGE_NAME  # noqa: F401 - re-exported
from railvib_ros.model.assembly import WHEEL_NAMES

PARAMETERS_FILE = 'nodes.yaml'

TRACK_NODE = 'track_irregularity'
SIMULATOR_NODE = 'vehicle_simulator'
RECORDER_NODE = 'bag_recorder'

WHEELS: tuple[str, ...] = WHEEL_NAMES
"""Wheel names in the order of every per-wheel array (the model's)."""

IRREGULARITY_TOPIC = '/railvib/track/irregularity'
STEP_TOPIC = '/railvib/vehicle/step'
CLOCK_TOPIC = '/clock'
STATUS_TOPIC = '/railvib/vehicle/status'
READY_TOPIC = '/railvib/ready'
"""Latched start-up handshake reports (railvib_ros.readiness), JSON in std_msgs/String: one
topic for the whole domain, the reports name their nodes in full."""
DIAGNOSTICS_TOPIC = '/diagnostics'
"""Each node's health (railvib_ros.health) as diagnostic_msgs/DiagnosticArray, once a second."""

# The names here are those in the root namespace; the nodes use them relative (relative()), so
# a namespaced node's topics are <namespace>/railvib/... Message layouts: the irregularity chunk
# in railvib_ros.stream, the aggregated step record in railvib_ros.step_record.

FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
ACCEL_STAMPED = 'geometry_msgs/msg/AccelStamped'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
STRING = 'std_msgs/msg/String'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'


def hub_acceleration_topic(wheel: str) -> str:
    """Return the AccelStamped topic of ``wheel`` (vertical hub acceleration, m/s²).

    Raises:
        ValueError: if ``wheel`` is not one of :data:`WHEELS`.
    """
    _check_wheel(wheel)
    return f'/railvib/vehicle/hub_acceleration/{wheel}'


def contact_force_topic(wheel: str) -> str:
    """Return the WrenchStamped topic of ``wheel`` (vertical wheel-rail contact force, N).

    Raises:
        ValueError: if ``wheel`` is not one of :data:`WHEELS`.
    """
    _check_wheel(wheel)
    return f'/railvib/vehicle/contact_force/{wheel}'


def _check_wheel(wheel: str) -> None:
    if wheel not in WHEELS:
        raise ValueError(f'unknown wheel {wheel!r}; expected one of {", ".join(WHEELS)}')


TYPED_TOPICS: tuple[str, ...] = tuple(hub_acceleration_topic(w) for w in WHEELS) + tuple(
    contact_force_topic(w) for w in WHEELS
)
"""The 16 per-wheel typed output topics (8 AccelStamped, then 8 WrenchStamped)."""

TOPIC_TYPES: dict[str, str] = {
    IRREGULARITY_TOPIC: FLOAT64_MULTI_ARRAY,
    STEP_TOPIC: FLOAT64_MULTI_ARRAY,
    CLOCK_TOPIC: CLOCK,
    STATUS_TOPIC: STRING,
    READY_TOPIC: STRING,
    DIAGNOSTICS_TOPIC: DIAGNOSTIC_ARRAY,
    **{hub_acceleration_topic(w): ACCEL_STAMPED for w in WHEELS},
    **{contact_force_topic(w): WRENCH_STAMPED for w in WHEELS},
}
"""Every topic of the graph, by its name in the root namespace, and its ROS type name."""

ABSOLUTE_TOPICS = frozenset({CLOCK_TOPIC, DIAGNOSTICS_TOPIC, READY_TOPIC})
"""Topics that stay where they are in a namespace: /clock and /diagnostics by ROS convention,
the handshake because its reports name nodes by their full names."""


def relative(topic: str) -> str:
    """``topic`` as the nodes name it: relative (but :data:`ABSOLUTE_TOPICS`), so that a
    namespace (``-r __ns:=/car2``) or a remap moves it; in the root namespace it resolves to
    ``topic`` itself."""
    return topic if topic in ABSOLUTE_TOPICS else topic.lstrip('/')


def topic_type(name: str) -> str | None:
    """The ROS type of a graph topic named as in the root namespace, relative, or resolved in
    a namespace (``/car2/railvib/vehicle/step``); None if ``name`` is none of them."""
    if name in TOPIC_TYPES:
        return TOPIC_TYPES[name]
    for topic, type_name in TOPIC_TYPES.items():
        if topic not in ABSOLUTE_TOPICS and (name == relative(topic) or name.endswith(topic)):
            return type_name
    return None


@dataclass(frozen=True, kw_only=True)
class NodeSpec:
    """One node of the graph: ROS node name, console script and its Python module.

    ``module`` is what ``python -m`` runs when the console script is not installed.
    """

    name: str
    executable: str
    module: str


NODES: dict[str, NodeSpec] = {
    spec.name: spec
    for spec in (
        NodeSpec(name=TRACK_NODE, executable=TRACK_NODE,
                 module='railvib_ros.nodes.track_irregularity'),
        NodeSpec(name=SIMULATOR_NODE, executable=SIMULATOR_NODE,
                 module='railvib_ros.nodes.vehicle_simulator'),
        NodeSpec(name=RECORDER_NODE, executable=RECORDER_NODE,
                 module='railvib_ros.nodes.recorder'),
    )
}
"""The graph's nodes by name. They may start in any order (railvib_ros.readiness)."""

FULL_RUN_PARAMETERS: dict[str, dict[str, list[str]]] = {
    TRACK_NODE: {'wait_for_nodes': [SIMULATOR_NODE, RECORDER_NODE]},
    SIMULATOR_NODE: {'wait_for_nodes': [RECORDER_NODE]},
}
"""Overrides of ``nodes.yaml`` for a full run with a recorder (launch file, demo, benchmarks):
the generator streams once the simulator and the recorder are matched with it and with each
other; a simulator (re)started into a running stream steps once the recorder has its output."""


def parameters_file() -> Path:
    """Return the path of ``config/nodes.yaml`` (``node_name: ros__parameters:`` form).

    Raises:
        ConfigError: if no config directory can be found.
    """
    return config_path(PARAMETERS_FILE)
