"""Declaring ROS parameters with descriptors, shared by every node of the project.

Thin ROS helper: a table of :class:`ParamSpec` is declared with
``ParameterDescriptor`` (description, ``FloatingPointRange``/``IntegerRange``
with ``step=0``, ``read_only`` for structure) and read back as a dict.
"""

from dataclasses import dataclass
from typing import Any, Optional, Tuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, description, optional numeric range, read-only flag."""

    name: str
    default: Any
    description: str
    value_range: Optional[Tuple[float, float]] = None
    read_only: bool = False


def descriptor_for(spec):
    """``ParameterDescriptor`` of ``spec`` (range only for scalar numbers)."""
    descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.value_range is not None:
        low, high = spec.value_range
        if isinstance(spec.default, bool):
            pass
        elif isinstance(spec.default, int):
            descriptor.integer_range = [
                IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(spec.default, float):
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return descriptor


def _is_float_spec(spec):
    default = spec.default
    if isinstance(default, list):
        return bool(default) and all(isinstance(v, float) for v in default)
    return isinstance(default, float)


def as_declared_type(spec, value):
    """``value`` as the spec's type where a user typed a whole number for a float (``50`` for
    ``50.0``, ``[1, 0, 0]`` for ``[1.0, 0.0, 0.0]``); anything else unchanged (rclpy then
    refuses a wrong type, naming the parameter)."""
    if not _is_float_spec(spec):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, (list, tuple)) and value and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


def declare_all(node, specs):
    """Declare every spec on ``node``; return ``{name: value}``.

    A whole number given for a float parameter (command line, params file, or a runtime set) is
    taken as that float.

    Raises
    ------
    rclpy.exceptions.ParameterException
        (from rclpy) when an override is of the wrong type or out of range;
        the message names the parameter.
    """
    by_name = {spec.name: spec for spec in specs}
    # rclpy keeps the command line's and params files' values here until they are declared;
    # it has no public way to convert them, so the whole numbers are turned into floats here.
    overrides = node._parameter_overrides
    for name, override in list(overrides.items()):
        if name in by_name:
            converted = as_declared_type(by_name[name], override.value)
            if converted is not override.value:
                overrides[name] = Parameter(name, value=converted)

    def convert(parameters):
        return [Parameter(p.name, value=as_declared_type(by_name[p.name], p.value))
                if p.name in by_name else p for p in parameters]
    node.add_pre_set_parameters_callback(convert)
    values = {}
    for spec in specs:
        parameter = node.declare_parameter(spec.name, spec.default, descriptor_for(spec))
        values[spec.name] = parameter.value
    return values


def parameter_help(specs):
    """Lines describing ``specs`` for a node's ``--help``: name, default, range, description."""
    lines = []
    for spec in specs:
        facts = [f'default {spec.default!r}']
        if spec.value_range is not None:
            facts.append(f'range {spec.value_range[0]:g} to {spec.value_range[1]:g}')
        if spec.read_only:
            facts.append('read-only')
        lines.append(f'  {spec.name} ({", ".join(facts)})')
        lines.append(f'      {spec.description}')
    return lines
