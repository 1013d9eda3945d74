"""The one description of the railvib_ros ROS 2 graph: nodes, executables, topics, layouts.

The launch file (``launch/railvib.launch.py``), the demo runner and the test harness
(:mod:`railvib_ros.harness.graph_runner`) all read this module, so node names, executables, the
parameters file and topic names cannot drift apart. It imports no ROS package (QoS profiles
are in :mod:`railvib_ros.nodes.common`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from railvib_ros.config import config_path, Field, in_range, load_yaml, non_negative, validate
from railvib_ros.config import PACKAGE_NAME  # noqa: F401 - re-exported
from railvib_ros.errors import ConfigError
from railvib_ros.model.wheels import WHEEL_NAMES

__all__ = ['ABSOLUTE_TOPICS', 'ACCEL_STAMPED', 'CLOCK', 'CLOCK_TOPIC', 'contact_force_topic',
           'DAMPING_PARAMETER', 'DIAGNOSTIC_ARRAY', 'DIAGNOSTICS_TOPIC', 'FLOAT64_MULTI_ARRAY',
           'full_run', 'full_run_parameters', 'hub_acceleration_topic', 'IRREGULARITY_TOPIC',
           'LATCHED_TOPICS', 'launch_arguments', 'launch_defaults', 'LAUNCH_FILE', 'LAUNCH_SCHEMA',
           'LaunchedNode', 'NODES', 'NodeSpec', 'PARAMETERS_FILE', 'parameters_file',
           'PROGRESS_TOPIC', 'RAMP_PARAMETER', 'READY_TOPIC', 'RECORDER_NODE', 'relative',
           'root_name', 'SIMULATOR_NODE', 'STATUS_TOPIC', 'STEP_BATCH_TOPIC', 'step_batch_topic',
           'STEP_LAYOUT_TOPIC', 'STEP_TOPIC', 'STIFFNESS_PARAMETER', 'STRING', 'topic_type',
           'TOPIC_TYPES', 'TRACK_NODE', 'TYPED_TOPICS', 'WHEELS', 'WRENCH_STAMPED']

PARAMETERS_FILE = 'nodes.yaml'
LAUNCH_FILE = 'launch.yaml'

TRACK_NODE = 'track_irregularity'
SIMULATOR_NODE = 'vehicle_simulator'
RECORDER_NODE = 'bag_recorder'

STIFFNESS_PARAMETER = 'elastic_layer_stiffness_n_per_m'
"""The simulator's live elastic-layer stiffness Ks3 per wheel (N/m)."""
DAMPING_PARAMETER = 'elastic_layer_damping_n_s_per_m'
"""The simulator's live elastic-layer damping Cs3 per wheel (N·s/m)."""
RAMP_PARAMETER = 'stiffness_ramp_s'
"""The simulator's live ramp time of a Ks3/Cs3 change (s)."""

WHEELS: tuple[str, ...] = WHEEL_NAMES
"""Wheel names in the order of every per-wheel array (the model's)."""

IRREGULARITY_TOPIC = '/railvib/track/irregularity'
STEP_TOPIC = '/railvib/vehicle/step'
CLOCK_TOPIC = '/clock'
STATUS_TOPIC = '/railvib/vehicle/status'
STEP_BATCH_TOPIC = '/railvib/vehicle/step_batch'
"""Optional (simulator ``batch_steps``): n step records per message, for high-rate consumers
(layout: railvib_ros.protocol.step_record.BATCH_LABEL)."""
STEP_LAYOUT_TOPIC = '/railvib/vehicle/step_layout'
"""The step record's field names (railvib_ros.protocol.step_record.LAYOUT_JSON), latched."""
READY_TOPIC = '/railvib/ready'
"""Latched start-up handshake reports (railvib_ros.protocol.readiness), JSON in std_msgs/String:
one topic for the whole domain, the reports name their nodes in full."""
PROGRESS_TOPIC = '/railvib/progress'
"""Flow control (railvib_ros.protocol.flow): consumers' progress reports, JSON in std_msgs/String;
one topic for the domain, the reports name their nodes, streams and topics in full."""
DIAGNOSTICS_TOPIC = '/diagnostics'
"""Each node's health (railvib_ros.protocol.health) as diagnostic_msgs/DiagnosticArray, once a
second."""

# The names here are those in the root namespace; the nodes use them relative (relative()), so
# a namespaced node's topics are <namespace>/railvib/... Message layouts: the irregularity chunk
# in railvib_ros.protocol.stream, the aggregated step record in railvib_ros.protocol.step_record.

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
    STEP_BATCH_TOPIC: FLOAT64_MULTI_ARRAY,
    CLOCK_TOPIC: CLOCK,
    STATUS_TOPIC: STRING,
    STEP_LAYOUT_TOPIC: STRING,
    READY_TOPIC: STRING,
    PROGRESS_TOPIC: STRING,
    DIAGNOSTICS_TOPIC: DIAGNOSTIC_ARRAY,
    **{hub_acceleration_topic(w): ACCEL_STAMPED for w in WHEELS},
    **{contact_force_topic(w): WRENCH_STAMPED for w in WHEELS},
}
"""Every topic of the graph, by its name in the root namespace, and its ROS type name."""

ABSOLUTE_TOPICS = frozenset({CLOCK_TOPIC, DIAGNOSTICS_TOPIC, READY_TOPIC, PROGRESS_TOPIC})
"""Topics that stay where they are in a namespace: /clock and /diagnostics by ROS convention,
the handshake because its reports name nodes by their full names."""


LATCHED_TOPICS = frozenset({READY_TOPIC, STEP_LAYOUT_TOPIC})
"""Published once (or on change) with transient-local durability: a late subscriber, or the
recorder, subscribes transient local to get the last message."""


def relative(topic: str) -> str:
    """``topic`` as the nodes name it: relative (but :data:`ABSOLUTE_TOPICS`), so that a
    namespace (``-r __ns:=/car2``) or a remap moves it; in the root namespace it resolves to
    ``topic`` itself."""
    return topic if topic in ABSOLUTE_TOPICS else topic.lstrip('/')


def step_batch_topic(step_topic: str) -> str:
    """The step-batch topic beside a step topic named in any of the ways :func:`root_name`
    takes (``/car2/railvib/vehicle/step`` → ``/car2/railvib/vehicle/step_batch``).

    Raises:
        ValueError: if ``step_topic`` is not a step topic.
    """
    if root_name(step_topic) != STEP_TOPIC:
        raise ValueError(f'{step_topic!r} is not a step topic')
    return step_topic + STEP_BATCH_TOPIC.removeprefix(STEP_TOPIC)


def root_name(name: str) -> str | None:
    """The root-namespace name of a graph topic named as in the root namespace, relative, or
    resolved in a namespace (``/car2/railvib/vehicle/step``); None if it is none of them."""
    if name in TOPIC_TYPES:
        return name
    for topic in TOPIC_TYPES:
        if topic not in ABSOLUTE_TOPICS and (name == relative(topic) or name.endswith(topic)):
            return topic
    return None


def topic_type(name: str) -> str | None:
    """The ROS type of a graph topic named as :func:`root_name` takes it; None if unknown."""
    root = root_name(name)
    return None if root is None else TOPIC_TYPES[root]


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
"""The graph's nodes by name. They may start in any order (railvib_ros.protocol.readiness)."""

LAUNCH_SCHEMA = {
    'namespace': Field(str, description='namespace of the whole graph ("" = the root)'),
    'vehicles': Field(int, in_range(1, 64), 'vehicles; more than one run in car1..carN'),
    'car_spacing_m': Field(float, non_negative, 'car k starts (k-1) x this behind car 1 (m)'),
    'record': Field(bool, description='run the bag recorder'),
    'bag_path': Field(str, description='bag directory ("" = rosbag2_<UTC time> in the cwd)'),
    'use_sim_time': Field(bool, description='every node on /clock, published by car 1'),
    'params_file': Field(str, description='node parameters ("" = config/nodes.yaml)'),
    'impacts': Field(bool, description='Hertz contact fed the stream at the sub-step rate: '
                     'impacts (joints, dips, flats) as the track gives them'),
    'impact_substeps': Field(int, in_range(2, 100), 'impacts: sub-steps a step, each fed its '
                             'own sample'),
}
"""The arguments of a run (``launch/railvib.launch.py``; defaults in ``config/launch.yaml``)."""


@dataclass(frozen=True, kw_only=True)
class LaunchedNode:
    """One node process of a run: which node, in which namespace, with which overrides of the
    parameters file."""

    name: str
    namespace: str = ''
    parameters: dict[str, Any] = field(default_factory=dict)


def launch_defaults() -> dict[str, Any]:
    """The run arguments of ``config/launch.yaml``, validated (:data:`LAUNCH_SCHEMA`).

    Raises:
        ConfigError: a missing, unknown or ill-typed key (one line).
    """
    path = config_path(LAUNCH_FILE)
    return validate(load_yaml(path), LAUNCH_SCHEMA, source=str(path))


def launch_arguments(given: Mapping[str, str]) -> dict[str, Any]:
    """The run arguments from the strings a launch command line gives (YAML scalars, as
    ``ros2 launch … vehicles:=2 record:=false``), the rest from ``config/launch.yaml``.

    Raises:
        ConfigError: an unknown argument, or a value of the wrong type or out of range.
    """
    unknown = sorted(set(given) - set(LAUNCH_SCHEMA))
    if unknown:
        raise ConfigError(f'unknown launch argument(s) {", ".join(unknown)}; known: '
                          f'{", ".join(LAUNCH_SCHEMA)}')
    values = launch_defaults()
    for name, text in given.items():
        # a string argument stays as given ('' included); the others are YAML scalars
        values[name] = text if LAUNCH_SCHEMA[name].kind is str else yaml.safe_load(text)
    return validate(values, LAUNCH_SCHEMA, source='launch arguments')


def full_run(**arguments: Any) -> list[LaunchedNode]:
    """The nodes of a run, in start order (any order works, railvib_ros.protocol.readiness).

    ``arguments`` are those of :data:`LAUNCH_SCHEMA` but ``params_file`` (the caller starts the
    nodes with that file; the overrides returned are on top of it); the others default to
    ``config/launch.yaml``.

    Each vehicle is a simulator and its generator in ``<namespace>`` (one vehicle) or
    ``<namespace>/car<k>``; car k starts ``(k - 1) * car_spacing_m`` behind car 1 on the same
    rail (same track preset and seed: the profile is a function of the track position). With
    ``record`` one recorder in ``<namespace>`` records every vehicle's step and irregularity
    topics into one bag; the generators stream once their simulator and the recorder are
    matched with them and each other, and a simulator (re)started into a running stream steps
    once the recorder has its output. ``use_sim_time``: every node follows ``/clock``, which
    car 1's simulator publishes.

    Raises:
        ConfigError: an unknown argument or a bad value (one line).
    """
    schema = {name: spec for name, spec in LAUNCH_SCHEMA.items() if name != 'params_file'}
    unknown = sorted(set(arguments) - set(schema))
    if unknown:
        raise ConfigError(f'full_run: unknown argument(s) {", ".join(unknown)}')
    defaults = launch_defaults()
    values = validate({name: arguments.get(name, defaults[name]) for name in schema}, schema,
                      source='run arguments')
    namespace, vehicles, record = values['namespace'], values['vehicles'], values['record']
    root = '/' + namespace.strip('/') if namespace.strip('/') else ''
    cars = [root] if vehicles == 1 else [f'{root}/car{k}' for k in range(1, vehicles + 1)]
    recorder = f'{root}/{RECORDER_NODE}'
    use_sim_time = values['use_sim_time']
    sim_time = {'use_sim_time': True} if use_sim_time else {}
    nodes = []
    if record:
        parameters: dict[str, Any] = {**sim_time}
        if values['bag_path']:
            parameters['bag_path'] = values['bag_path']
        if vehicles > 1:  # relative to the recorder's namespace
            parameters['topics'] = [f'{car[len(root) + 1:]}/{relative(topic)}' for car in cars
                                    for topic in (STEP_TOPIC, STEP_LAYOUT_TOPIC,
                                                  IRREGULARITY_TOPIC)]
        nodes.append(LaunchedNode(name=RECORDER_NODE, namespace=root, parameters=parameters))
    impacts = _impact_parameters(values['impact_substeps']) if values['impacts'] else {}
    for index, car in enumerate(cars):
        clock = {'publish_clock': True} if use_sim_time and index == 0 else {}
        # no empty list: launch_ros refuses one as a parameter value (record:=false failed)
        nodes.append(LaunchedNode(name=SIMULATOR_NODE, namespace=car, parameters={
            **({'wait_for_nodes': [recorder]} if record else {}), **sim_time, **clock,
            **impacts.get(SIMULATOR_NODE, {})}))
        start = {'start_position_m': -index * values['car_spacing_m']} if index else {}
        nodes.append(LaunchedNode(name=TRACK_NODE, namespace=car, parameters={
            'wait_for_nodes': [SIMULATOR_NODE] + ([recorder] if record else []),
            **start, **sim_time, **impacts.get(TRACK_NODE, {})}))
    return nodes


def _impact_parameters(substeps: int) -> dict[str, dict[str, Any]]:
    """Node overrides of ``impacts``: Hertz contact over ``substeps`` sub-steps a step, each
    fed its own sample; the stream's messages as long in time as at 1 sample a step (the
    package's nodes.yaml chunk_samples x substeps: overrides, so above a params file's)."""
    step_s = load_yaml(config_path('vehicle.yaml'))['simulation']['output_step_s']
    chunk = load_yaml(parameters_file())[TRACK_NODE]['ros__parameters']['chunk_samples']
    return {SIMULATOR_NODE: {'scheme': 'hertz', 'substeps': substeps,
                             'input_samples_per_step': substeps},
            TRACK_NODE: {'sample_rate_hz': substeps / step_s, 'chunk_samples': chunk * substeps}}


def full_run_parameters(**arguments: Any) -> dict[str, dict[str, Any]]:
    """Overrides of ``nodes.yaml`` by node name for one vehicle with a recorder in the root
    namespace, as :func:`full_run` gives them (demo, benchmarks, tests that start the nodes
    themselves, in their own order); ``arguments``: more of :func:`full_run`'s (``impacts``)."""
    return {node.name: node.parameters for node in full_run(
        **{'namespace': '', 'vehicles': 1, 'record': True, 'bag_path': '', **arguments})}


def parameters_file() -> Path:
    """Return the path of ``config/nodes.yaml`` (``node_name: ros__parameters:`` form).

    Raises:
        ConfigError: if no config directory can be found.
    """
    return config_path(PARAMETERS_FILE)
