"""Declaring node parameters from one spec list, with defaults from ``config/nodes.yaml``.

Each node lists its parameters once as :class:`ParameterSpec` (type, unit, range, read-only);
the default values come from the node's ``ros__parameters`` section of ``config/nodes.yaml``
(or, where the spec says so, from the vehicle/track preset), and a ``--params-file`` or
``-p`` override on the command line wins over both, as usual in ROS 2.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

from railvib_ros.protocol import graph
from railvib_ros.config import at_least, at_most, coerce, load_yaml, one_of
from railvib_ros.errors import ConfigError

__all__ = ['check_parameter_changes', 'declare_parameters', 'node_defaults', 'numeric_forms_of',
           'ParameterSpec', 'refuse_unknown_parameters']

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    list: ParameterType.PARAMETER_STRING_ARRAY,
}


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter.

    Attributes:
        name: parameter name.
        kind: bool, int, float, str or list (a list of strings).
        description: what it is, with its unit.
        read_only: True when it cannot change while the node runs.
        low, high: inclusive range for numbers (``None``: unbounded).
        choices: allowed strings (empty: any).
    """

    name: str
    kind: type
    description: str
    read_only: bool = True
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        """The ROS ParameterDescriptor (type, description, range, read_only)."""
        description = self.description
        if self.choices:
            description += f' (one of: {", ".join(self.choices)})'
        # a live parameter is dynamically typed so that a value of the wrong type reaches the
        # node's own check (problem()) and is refused with its reason, not rclpy's type code
        descriptor = ParameterDescriptor(name=self.name, type=_TYPES[self.kind],
                                         description=description, read_only=self.read_only,
                                         dynamic_typing=not self.read_only)
        if self.kind is float and self.low is not None and self.high is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.low), to_value=float(self.high), step=0.0)]
        if self.kind is int and self.low is not None and self.high is not None:
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.low), to_value=int(self.high), step=0)]
        return descriptor

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable, or ``None`` when it is (the checks of the config
        files, :mod:`railvib_ros.config`)."""
        try:
            value = coerce(list(value) if self.kind is list else value, self.kind,
                           item_kind=str)
        except TypeError as exc:
            return f'{self.name} {exc}, got {value!r}'
        checks: list[Callable[[Any], str | None]] = []
        if self.low is not None:
            checks.append(at_least(self.low))
        if self.high is not None:
            checks.append(at_most(self.high))
        if self.choices:
            checks.append(one_of(*self.choices))
        for check in checks:
            if (text := check(value)) is not None:
                return f'{self.name} {text}, got {value!r}'
        return None


def node_defaults(node_name: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node_name`` in the package's ``config/nodes.yaml``.

    Raises:
        ConfigError: missing section or a malformed file.
    """
    path = graph.parameters_file()
    data = load_yaml(path)
    section = data.get(node_name)
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
        raise ConfigError(f'{path}: {node_name}.ros__parameters: missing section')
    return dict(section['ros__parameters'])


def declare_parameters(node: Node, specs: Sequence[ParameterSpec],
                       defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Declare every spec with its default; return the values in effect after overrides.

    Raises:
        ConfigError: a default is missing or unknown, or a value (default or override) is
            invalid; the message names the parameter.
    """
    names = {spec.name for spec in specs}
    unknown = sorted(set(defaults) - names - {'use_sim_time'})
    if unknown:
        raise ConfigError(f'{node.get_name()}: parameter {unknown[0]}: unknown parameter')
    values: dict[str, Any] = {}
    for spec in specs:
        if spec.name not in defaults:
            raise ConfigError(f'{node.get_name()}: parameter {spec.name}: no default')
        default = defaults[spec.name]
        if spec.kind is float and isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        try:
            value = _declare(node, spec, default)
        except Exception as error:  # noqa: BLE001 - rclpy raises several types for bad values
            raise ConfigError(f'{node.get_name()}: parameter {spec.name}: {error}') from None
        if value is None:
            raise ConfigError(f'{node.get_name()}: parameter {spec.name}: no value')
        problem = spec.problem(value)
        if problem:
            raise ConfigError(f'{node.get_name()}: parameter {problem}')
        values[spec.name] = float(value) if spec.kind is float else value
    return values


def _declare(node: Node, spec: ParameterSpec, default: Any) -> Any:
    """Declare one parameter; return its value (the override where one is given; None: the
    override has no value)."""
    override = getattr(node, '_parameter_overrides', {}).get(spec.name)
    if spec.kind is list and not (default if override is None else override.value):
        # rclpy types a [] default as a byte array, and `[]` in a params file or on the
        # command line comes as "not set"; a STRING_ARRAY declared without a value is "not
        # set" too, and get/dump then answer nothing for the whole request. So the empty list
        # is declared typed, by the step declare_parameter takes after its type inference.
        node._declare_parameter_common(
            [Parameter(spec.name, Parameter.Type.STRING_ARRAY, [])],
            {spec.name: spec.descriptor()})
        return []
    if spec.kind is list and not default:
        default = Parameter.Type.STRING_ARRAY  # the override gives the value
    value = node.declare_parameter(spec.name, default, spec.descriptor()).value
    return list(value) if spec.kind is list and value is not None else value


def check_parameter_changes(node: Node, specs: Mapping[str, ParameterSpec],
                            parameters: Sequence[Parameter]) -> SetParametersResult:
    """Validate a set-parameters request against the specs (type, finiteness, range); an
    on-set callback of ``node``."""
    for parameter in parameters:
        spec = specs.get(parameter.name)
        if spec is None:
            continue  # use_sim_time and other rclpy parameters
        problem = spec.problem(parameter.value)
        if problem:
            for name in (p.name for p in parameters if p.name in specs):
                # rclpy gave a dynamically typed descriptor the refused value's type before
                # asking: the descriptor is to describe the value the node keeps
                node.describe_parameter(name).type = node.get_parameter(name).type_.value
            return SetParametersResult(successful=False, reason=problem)
    return SetParametersResult(successful=True)


def numeric_forms_of(specs: Mapping[str, ParameterSpec]) -> Callable[
        [list[Parameter]], list[Parameter]]:
    """A pre-set callback (``Node.add_pre_set_parameters_callback``) taking the forms
    ``ros2 param set`` sends for a float: an integer (``200000000``) or a numeric string
    (``2.0e8``, which YAML 1.1 does not read as a number) become the float; anything else is
    passed on, to be refused by rclpy's type check with its reason."""
    def convert(parameters: list[Parameter]) -> list[Parameter]:
        converted = []
        for parameter in parameters:
            spec = specs.get(parameter.name)
            value = parameter.value
            if spec is not None and spec.kind is float and not isinstance(value, (bool, float)):
                try:
                    parameter = Parameter(parameter.name, Parameter.Type.DOUBLE, float(value))
                except (TypeError, ValueError):
                    pass  # not a number: the type check refuses it
            converted.append(parameter)
        return converted

    return convert


def refuse_unknown_parameters(node: Node) -> None:
    """A parameter given on the command line or in a params file that the node does not
    declare is a mistake (a typo would otherwise be ignored without a word).

    Raises:
        ConfigError: naming the unknown parameters and the known ones.
    """
    # rclpy keeps the overrides of its arguments here and offers no public accessor
    given = getattr(node, '_parameter_overrides', {})
    unknown = sorted(name for name in given
                     if not node.has_parameter(name) and not name.startswith('qos_overrides.'))
    if unknown:
        raise ConfigError(f'{node.get_name()}: unknown parameter(s) {", ".join(unknown)} '
                          '(see the node\'s parameters in config/nodes.yaml)')
