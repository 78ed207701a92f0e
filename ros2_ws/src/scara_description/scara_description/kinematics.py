"""Kinematics of a 4-DOF SCARA (RRPR) of the Yamaha YK400XE / Epson T3 class.

Joints ``q = (shoulder [rad], elbow [rad], quill [m], wrist [rad])``. The base frame follows REP-103
(z up). The quill moves down for positive ``q[2]``. The flange frame points its z axis down, toward the
work: ``R = Rz(q0 + q1 + q3) @ Rx(pi)``, so a camera rig whose optical axes follow the flange z axis
looks at the table.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array
from scara_description.transforms import homogeneous, rot_x, rot_z, wrap_angle

PLANAR_JOINTS = (0, 1, 3)  # shoulder, elbow, wrist: the joints that move the flange in the table plane

JOINT_NAMES = ("shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint")


class InvalidJointStateError(IbvsInputError):
    """A joint vector is malformed (wrong length, NaN/inf)."""


def reorder_joint_state(names: Sequence[str], positions: Sequence[float], velocities: Sequence[float],
                        wanted: Sequence[str] = JOINT_NAMES) -> tuple[np.ndarray, np.ndarray | None]:
    """Positions (and velocities, None when not given for every joint) of a joint state in ``wanted`` order;
    :class:`InvalidJointStateError` when a joint is missing or the arrays are shorter than the names."""
    names = list(names)
    missing = [name for name in wanted if name not in names]
    if missing or len(positions) != len(names):
        raise InvalidJointStateError(f"joint state without the joints {missing or list(wanted)} "
                                     f"({len(names)} names, {len(positions)} positions)")
    order = [names.index(name) for name in wanted]
    q = np.array([positions[i] for i in order], dtype=float)
    qdot = np.array([velocities[i] for i in order], dtype=float) if len(velocities) == len(names) else None
    return q, qdot


class UnreachablePoseError(IbvsInputError):
    """An inverse-kinematics request lies outside the SCARA's workspace or joint limits."""


@dataclass(frozen=True)
class JointLimits:
    """Position box, velocity and acceleration magnitudes of each joint."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def from_kinematics(cls, kinematics: ScaraKinematics) -> JointLimits:
        """The limits stored with a robot model."""
        return cls(kinematics.joint_names, kinematics.lower, kinematics.upper, kinematics.velocity_limits,
                   kinematics.acceleration_limits)

    def scale_into_velocity(self, velocity: np.ndarray) -> tuple[np.ndarray, float]:
        """``velocity`` scaled by one factor (direction kept) so that no joint exceeds its velocity limit;
        returns the scaled vector and the factor (1 when inside)."""
        ratio = float(np.max(np.abs(velocity) / self.velocity))
        return (velocity / ratio, 1.0 / ratio) if ratio > 1.0 else (velocity, 1.0)

    def limit_acceleration(self, velocity: np.ndarray, previous: np.ndarray,
                           period: float) -> tuple[np.ndarray, bool]:
        """The velocity reachable from ``previous`` within ``period`` s: the change is scaled by one factor
        (its direction kept) so that no joint accelerates beyond its limit. Returns it and whether it was
        limited."""
        change = np.asarray(velocity, dtype=float) - previous
        ratio = float(np.max(np.abs(change) / (self.acceleration * period)))
        if ratio <= 1.0:
            return np.asarray(velocity, dtype=float), False
        return previous + change / ratio, True

    def velocity_bounds_for_positions(self, q: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
        """The joint-velocity box that keeps every joint inside its position limits for ``period`` s.

        The box always contains 0; a joint at (or past) a limit may only move back.
        """
        lower = np.minimum(0.0, (self.lower - q) / period)
        upper = np.maximum(0.0, (self.upper - q) / period)
        return lower, upper


@dataclass(frozen=True)
class ScaraKinematics:
    """Forward kinematics, geometric Jacobian and inverse kinematics of the SCARA.

    Defaults: arms 0.225 m and 0.175 m, J1 +-132 deg, J2 +-145 deg, quill stroke 0.15 m, J4 +-360 deg.
    ``flange_height`` is the flange's height above the base frame with the quill fully up. Velocity limits
    are conservative lab defaults (rad/s, m/s), acceleration limits those of a lab SCARA of this class with a
    few hundred grams on the tool (rad/s^2, m/s^2: full speed in 0.125-0.25 s); both are the reference
    firmware's (``firmware/include/scara_config.h``) and are meant to be configured per robot.
    """

    link1_length: float = 0.225
    link2_length: float = 0.175
    flange_height: float = 0.30
    joint_names: tuple[str, ...] = JOINT_NAMES
    lower: np.ndarray = field(default_factory=lambda: np.array(
        [np.deg2rad(-132.0), np.deg2rad(-145.0), 0.0, np.deg2rad(-360.0)]))
    upper: np.ndarray = field(default_factory=lambda: np.array(
        [np.deg2rad(132.0), np.deg2rad(145.0), 0.15, np.deg2rad(360.0)]))
    velocity_limits: np.ndarray = field(default_factory=lambda: np.array([1.5, 2.0, 0.25, 3.0]))
    acceleration_limits: np.ndarray = field(default_factory=lambda: np.array([6.0, 8.0, 2.0, 12.0]))

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "velocity_limits", "acceleration_limits"):
            object.__setattr__(self, name, as_finite_array(name, getattr(self, name), (4,)))
        if np.any(self.lower >= self.upper):
            raise IbvsInputError(f"joint lower limits {self.lower} must be below upper limits {self.upper}")
        if np.any(self.velocity_limits <= 0.0) or np.any(self.acceleration_limits <= 0.0):
            raise IbvsInputError(f"velocity and acceleration limits must be positive, got {self.velocity_limits}, "
                                 f"{self.acceleration_limits}")
        if self.link1_length <= 0.0 or self.link2_length <= 0.0:
            raise IbvsInputError("link lengths must be positive")

    def _joints(self, q: np.ndarray) -> np.ndarray:
        return as_finite_array("joint positions q", q, (4,), InvalidJointStateError)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """4x4 transform base -> flange."""
        q = self._joints(q)
        a1, a2 = self.link1_length, self.link2_length
        position = np.array([
            a1 * np.cos(q[0]) + a2 * np.cos(q[0] + q[1]),
            a1 * np.sin(q[0]) + a2 * np.sin(q[0] + q[1]),
            self.flange_height - q[2],
        ])
        return homogeneous(rot_z(q[0] + q[1] + q[3]) @ rot_x(np.pi), position)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6x4 geometric Jacobian in the base frame: rows (vx, vy, vz, wx, wy, wz) of the flange origin."""
        q = self._joints(q)
        a1, a2 = self.link1_length, self.link2_length
        s1, c1 = np.sin(q[0]), np.cos(q[0])
        s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
        jac = np.zeros((6, 4))
        jac[0, 0] = -a1 * s1 - a2 * s12
        jac[1, 0] = a1 * c1 + a2 * c12
        jac[0, 1] = -a2 * s12
        jac[1, 1] = a2 * c12
        jac[2, 2] = -1.0
        jac[5, [0, 1, 3]] = 1.0
        return jac

    def planar_joint_velocities(self, q: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """Joint velocities, the quill at rest, that move the flange at the planar ``twist`` (vx, vy in m/s, yaw
        rate in rad/s; base frame): shoulder, elbow and wrist solve the Jacobian's x, y and yaw rows. Raises
        :class:`IbvsInputError` at the singularity (elbow straight)."""
        jacobian = self.jacobian(q)[np.ix_((0, 1, 5), PLANAR_JOINTS)]
        if abs(np.linalg.det(jacobian)) < 1e-9:
            raise IbvsInputError("the arm is singular (elbow straight): it cannot move the flange in the plane")
        velocity = np.zeros(4)
        velocity[list(PLANAR_JOINTS)] = np.linalg.solve(jacobian, as_finite_array("planar twist", twist, (3,)))
        return velocity

    def inverse(self, position: np.ndarray, yaw: float, elbow_up: bool = True) -> np.ndarray:
        """Joint vector placing the flange at ``position`` (base frame) with flange yaw ``yaw`` (rad).

        ``yaw`` is the angle of the flange x axis about the base z axis; ``elbow_up`` picks the branch
        with a positive elbow angle. Raises :class:`UnreachablePoseError` outside workspace or limits.
        """
        x, y, z = as_finite_array("position", position, (3,))
        a1, a2 = self.link1_length, self.link2_length
        cos_elbow = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
        if abs(cos_elbow) > 1.0:
            raise UnreachablePoseError(f"({x:.3f}, {y:.3f}) is outside the SCARA's reach")
        elbow = np.arccos(cos_elbow) * (1.0 if elbow_up else -1.0)
        shoulder = np.arctan2(y, x) - np.arctan2(a2 * np.sin(elbow), a1 + a2 * np.cos(elbow))
        shoulder = wrap_angle(shoulder)
        wrist = wrap_angle(yaw - shoulder - elbow)
        q = np.array([shoulder, elbow, self.flange_height - z, wrist])
        if np.any(q < self.lower) or np.any(q > self.upper):
            raise UnreachablePoseError(f"pose needs joints {q} outside the limits")
        return q

    def within_limits(self, q: np.ndarray, tolerance: float = 0.0) -> bool:
        """True when every joint lies inside its position limits (widened by ``tolerance``)."""
        q = self._joints(q)
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))
