"""Declaring ROS parameters with ranges and descriptions, and refusing bad values with a reason."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from hoap3_walk.parameter_spec import ParameterSpec


def declare(
    node: Node,
    name: str,
    default: Any,
    description: str,
    low: float | None = None,
    high: float | None = None,
    read_only: bool = False,
) -> Any:
    """Declare parameter `name` with a description and an inclusive [low, high] range; return its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    return node.declare_parameter(name, default, descriptor).value


def refuse_non_finite(parameters: list[Parameter]) -> SetParametersResult:
    """A parameter callback that refuses NaN and infinite floats (ranges do not catch NaN)."""
    for parameter in parameters:
        value = parameter.value
        values = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            return SetParametersResult(successful=False, reason=f"{parameter.name}: {value} is not a finite number")
    return SetParametersResult(successful=True)


def refuse_with(problem: Callable[[str, Any], str | None]) -> Callable[[list[Parameter]], SetParametersResult]:
    """A parameter callback refusing a change for which `problem(name, value)` gives a reason (None: fine).

    For what a range cannot check (a list's length): the first reason found is the refusal's reason.
    """

    def check(parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            reason = problem(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    return check


def declare_all(node: Node, specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare every parameter of `specs` (see `declare`); return their values by name."""
    values = {}
    for spec in specs:
        read_only = spec.read_only or bool(spec.fixed_because)
        if spec.string_array:
            descriptor = ParameterDescriptor(description=spec.text, read_only=read_only)
            values[spec.name] = node.declare_parameter(spec.name, Parameter.Type.STRING_ARRAY, descriptor).value
        else:
            values[spec.name] = declare(node, spec.name, spec.default, spec.text, spec.low, spec.high, read_only)
    return values
