"""Jogging the SCARA for lab trials, without ROS: joint or tool (flange frame) velocities inside the limits,
the key map of ``ibvs_jog``, hold-to-move timing, and ``--move`` steps.

Tool jogging moves the flange origin along the flange frame's x, y, z (z points down, toward the work) or
turns it about z (yaw), through the SCARA's geometric Jacobian (rows vx, vy, vz, wz; damped near the
stretched-arm singularity). Every command is scaled into the joint velocity limits (direction kept) and a
joint at a position limit is not driven further into it; the driver's safety gate checks again.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import JOINT_NAMES, ScaraKinematics
from scara_description.transforms import wrap_angle

TOOL_AXES = ("x", "y", "z", "yaw")
JOINT_KEYS = {"u": (0, 1), "j": (0, -1), "i": (1, 1), "k": (1, -1), "o": (2, 1), "l": (2, -1), "p": (3, 1),
              ";": (3, -1)}
TOOL_KEYS = {"w": (0, 1), "s": (0, -1), "a": (1, 1), "d": (1, -1), "f": (2, 1), "r": (2, -1), "q": (3, 1),
             "e": (3, -1)}
FIRST_REPEAT_S = 0.6
REPEAT_S = 0.15
DAMPING = 1e-3


class JogError(IbvsInputError):
    """A jog request names no joint or axis, or a step cannot be made."""


def scaled_into_limits(velocity: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The velocity scaled down (direction kept) so that no joint exceeds its limit."""
    ratio = float(np.max(np.abs(velocity) / limits))
    return velocity / ratio if ratio > 1.0 else velocity


def held_at_limits(velocity: np.ndarray, q: np.ndarray, kinematics: ScaraKinematics,
                   margin: float = 1e-3) -> np.ndarray:
    """Zero for a joint that would move further into a position limit it has reached."""
    velocity = velocity.copy()
    velocity[(q >= kinematics.upper - margin) & (velocity > 0)] = 0.0
    velocity[(q <= kinematics.lower + margin) & (velocity < 0)] = 0.0
    return velocity


def joint_velocity(joint: int, direction: float, speed: float, kinematics: ScaraKinematics) -> np.ndarray:
    """One joint at ``speed`` (a fraction of its velocity limit) in ``direction`` (+1 / -1)."""
    velocity = np.zeros(4)
    velocity[joint] = direction * speed * kinematics.velocity_limits[joint]
    return velocity


def tool_velocity(axis: int, direction: float, speed: float, q: np.ndarray, kinematics: ScaraKinematics,
                  linear_speed: float = 0.05, angular_speed: float = 0.5) -> np.ndarray:
    """Joint velocities moving the flange along (or about) one of its axes (x, y, z, yaw) at ``speed`` times
    ``linear_speed`` m/s or ``angular_speed`` rad/s, scaled into the joint velocity limits."""
    flange = kinematics.forward(q)
    twist = np.zeros(4)
    if axis < 3:
        twist[:3] = flange[:3, :3][:, axis] * direction * speed * linear_speed
    else:
        twist[3] = flange[:3, :3][2, 2] * direction * speed * angular_speed
    jacobian = kinematics.jacobian(q)[[0, 1, 2, 5], :]
    velocity = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + DAMPING ** 2 * np.eye(4), twist)
    return scaled_into_limits(velocity, kinematics.velocity_limits)


@dataclass
class KeyHold:
    """Hold-to-move from a terminal that sends a key again and again while it is held (auto-repeat): the
    motion lasts while repeats come (the first one after the terminal's repeat delay)."""

    key: str = ""
    pressed_at: float = 0.0
    last_at: float = 0.0

    def press(self, key: str, now: float) -> None:
        """A key arrived (a new press or a repeat)."""
        if key != self.key:
            self.key, self.pressed_at = key, now
        self.last_at = now

    def active(self, now: float) -> str:
        """The key still held at ``now``, or ``""`` once its repeats have stopped (released)."""
        if not self.key:
            return ""
        allowed = FIRST_REPEAT_S if self.last_at == self.pressed_at else REPEAT_S
        if now - self.last_at > allowed:
            self.key = ""
        return self.key

    def release(self) -> None:
        """Stop now (space, or the terminal was lost)."""
        self.key = ""


@dataclass(frozen=True)
class MoveStep:
    """One ``--move`` step: ``joint:NAME:DELTA`` (rad or m) or ``tool:AXIS:DELTA`` (m or rad, flange frame)."""

    kind: str
    index: int
    delta: float

    @classmethod
    def parse(cls, text: str) -> MoveStep:
        """``joint:shoulder_joint:+0.1``, ``joint:elbow:-0.2``, ``tool:x:0.02``, ``tool:yaw:-0.3``."""
        parts = text.split(":")
        if len(parts) != 3:
            raise JogError(f"--move {text!r}: expected joint:NAME:DELTA or tool:AXIS:DELTA")
        kind, name, delta = parts
        try:
            value = float(delta)
        except ValueError as exc:
            raise JogError(f"--move {text!r}: {delta!r} is not a number") from exc
        if kind == "joint":
            names = [n for n in JOINT_NAMES if n == name or n == f"{name}_joint"]
            if not names:
                raise JogError(f"--move {text!r}: no joint {name!r}; one of {JOINT_NAMES}")
            return cls("joint", JOINT_NAMES.index(names[0]), value)
        if kind == "tool" and name in TOOL_AXES:
            return cls("tool", TOOL_AXES.index(name), value)
        raise JogError(f"--move {text!r}: kind joint or tool, tool axes {TOOL_AXES}")

    def target(self, q: np.ndarray, kinematics: ScaraKinematics) -> np.ndarray:
        """The joints at the end of the step, from the joints ``q`` at its start."""
        if self.kind == "joint":
            target = q.copy()
            target[self.index] += self.delta
        else:
            flange = kinematics.forward(q)
            offset = np.zeros(3)
            yaw = float(np.arctan2(flange[1, 0], flange[0, 0]))
            if self.index < 3:
                offset[self.index] = self.delta
            else:
                yaw -= self.delta  # the flange z points down: a turn about it is a turn about -z of the base
            position = flange[:3, 3] + flange[:3, :3] @ offset
            target = kinematics.inverse(position, yaw, elbow_up=bool(q[1] >= 0.0))
            target[3] = q[3] + wrap_angle(target[3] - q[3])
        if not kinematics.within_limits(target):
            raise JogError(f"the step {self} leaves the joint limits (target {np.round(target, 4).tolist()})")
        return target


def toward(target: np.ndarray, q: np.ndarray, speed: float, kinematics: ScaraKinematics,
           gain: float = 3.0, tolerance: float = 5e-4) -> tuple[np.ndarray, bool]:
    """Joint velocity toward ``target`` (proportional, at most ``speed`` of the limits) and whether it is there."""
    error = target - q
    if float(np.max(np.abs(error))) < tolerance:
        return np.zeros(4), True
    return scaled_into_limits(gain * error, speed * kinematics.velocity_limits), False


def status_line(q: np.ndarray, kinematics: ScaraKinematics, mode: str, speed: float) -> str:
    """Joint positions with their limits, the mode and the speed, on one line."""
    units = ("rad", "rad", "m", "rad")
    joints = "  ".join(f"{name.split('_')[0]} {value:+.3f} [{low:+.2f}, {high:+.2f}] {unit}" for
                       name, value, low, high, unit in zip(JOINT_NAMES, q, kinematics.lower, kinematics.upper, units))
    return f"{mode} jog at {speed:.0%}: {joints}"
