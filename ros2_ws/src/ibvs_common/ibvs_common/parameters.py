"""Declaring ROS parameters with descriptors and ranges, in one call per parameter."""
from __future__ import annotations

from typing import Any

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import ScaraKinematics


def declare(node: Node, name: str, default: Any, description: str, *, minimum: float | None = None,
            maximum: float | None = None, read_only: bool = False, choices: tuple[str, ...] = ()) -> Any:
    """Declare ``name`` with a descriptor (description, range, read-only) and return its current value.

    ``minimum``/``maximum`` give a floating-point or integer range (by the default's type); ``choices``
    list the accepted strings, documented in the descriptor and checked at start-up.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if choices:
        descriptor.additional_constraints = "one of: " + ", ".join(choices)
    if minimum is not None or maximum is not None:
        if isinstance(default, bool):
            raise TypeError(f"parameter {name}: a range makes no sense for a bool")
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(minimum), to_value=int(maximum), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(minimum),
                                                                  to_value=float(maximum), step=0.0)]
    value = node.declare_parameter(name, default, descriptor).value
    if choices and value not in choices:
        raise IbvsInputError(f"parameter {name}={value!r} is not one of {choices}")
    return value


def declare_kinematics(node: Node) -> ScaraKinematics:
    """The SCARA model with its ``joint_velocity_limits`` and ``joint_acceleration_limits`` parameters (read-only;
    joint order shoulder, elbow, quill, wrist; rad/s, m/s and rad/s^2, m/s^2)."""
    defaults = ScaraKinematics()
    velocity = declare(node, "joint_velocity_limits", defaults.velocity_limits.tolist(), "largest joint speeds "
                       "(rad/s; quill m/s)", read_only=True)
    acceleration = declare(node, "joint_acceleration_limits", defaults.acceleration_limits.tolist(),
                           "largest joint accelerations (rad/s^2; quill m/s^2)", read_only=True)
    return ScaraKinematics(velocity_limits=np.array(velocity, dtype=float),
                           acceleration_limits=np.array(acceleration, dtype=float))
