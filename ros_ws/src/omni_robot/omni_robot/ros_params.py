"""Declaring ROS parameters with descriptors, shared by every node of the project.

Thin ROS helper: a table of :class:`ParamSpec` is declared with
``ParameterDescriptor`` (description, ``FloatingPointRange``/``IntegerRange``
with ``step=0``, ``read_only`` for structure) and read back as a dict.
"""

from dataclasses import dataclass
from typing import Any, Optional, Tuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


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


def declare_all(node, specs):
    """Declare every spec on ``node``; return ``{name: value}``.

    Raises
    ------
    rclpy.exceptions.ParameterException
        (from rclpy) when an override is of the wrong type or out of range;
        the message names the parameter.
    """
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
