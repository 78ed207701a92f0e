"""The joint-space IBVS law (Eq. 30-34) with a safe pseudo-inverse and the SCARA's joint limits.

``q_dot = J_T^+ (-lambda e - de/dt_target - integral)``: Eq. 34 plus the target-motion terms of Eq. 29-32.
Eq. 29 defines ``de/dt = J u + de/dt_target``; asking for ``de/dt = -lambda e`` gives
``J u = -lambda e - de/dt_target``, so the estimated target term is *subtracted* (the paper's Eq. 30 prints
it with a plus sign, i.e. with the opposite sign convention for the estimate). Both the target-motion
estimate (Eq. 32 or a predictor) and the integral term (Eq. 31) are inputs computed by the caller.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array
from scara_description.kinematics import JointLimits


class ControlLawError(IbvsInputError):
    """An input of the control law is malformed (NaN, size mismatch, non-positive period or gain)."""


def damped_pseudo_inverse(matrix: np.ndarray, damping: float = 0.0, rcond: float = 1e-6) -> np.ndarray:
    """Pseudo-inverse by SVD: singular values below ``rcond * s_max`` are dropped, the rest inverted as
    ``s / (s^2 + damping^2)`` (damped least squares; ``damping = 0`` gives Moore-Penrose)."""
    u, singular, vt = np.linalg.svd(matrix, full_matrices=False)
    keep = singular > rcond * (singular[0] if singular.size else 0.0)
    inverse = np.zeros_like(singular)
    inverse[keep] = singular[keep] / (singular[keep] ** 2 + damping ** 2)
    return (vt.T * inverse) @ u.T


def condition_number(matrix: np.ndarray) -> float:
    """Eq. 25: ratio of the largest to the smallest radius (singular value) of the feature-velocity
    ellipsoid of ``matrix``; ``inf`` when it has lost rank."""
    singular = np.linalg.svd(matrix, compute_uv=False)
    if singular.size == 0 or singular[-1] <= singular[0] * 1e-12:
        return float("inf")
    return float(singular[0] / singular[-1])


@dataclass(frozen=True)
class JointCommand:
    """One step of the law: the command and what shaped it."""

    velocity: np.ndarray
    error_norm: float
    condition_number: float
    velocity_scale: float
    position_limited: tuple[str, ...]

    @property
    def limited_by(self) -> str:
        """Which limits clamped this command: ``none``, ``velocity``, ``position`` or ``position+velocity``."""
        parts = (["position"] if self.position_limited else []) + (["velocity"] if self.velocity_scale < 1.0 else [])
        return "+".join(parts) or "none"


@dataclass(frozen=True)
class IbvsControlLaw:
    """Eq. 30-34 in joint space with position and velocity limits.

    Position limits: joints whose command would cross a limit within one control period are held at the
    largest admissible velocity and the remaining joints re-solve the task (so the others still serve
    it). Velocity limits: the whole vector is scaled by one factor, keeping its direction.
    """

    limits: JointLimits
    gain: float = 0.5
    damping: float = 0.0
    rcond: float = 1e-6

    def __post_init__(self) -> None:
        if not np.isfinite(self.gain) or self.gain <= 0.0:
            raise ControlLawError(f"gain must be positive, got {self.gain}")
        if not np.isfinite(self.damping) or self.damping < 0.0:
            raise ControlLawError(f"damping must be >= 0, got {self.damping}")

    def joint_velocity(self, jacobian: np.ndarray, error: np.ndarray, q: np.ndarray, period: float,
                       target_feature_velocity: np.ndarray | None = None,
                       integral_term: np.ndarray | None = None) -> JointCommand:
        """Joint velocities for feature error ``error = s - s*`` (k), total Jacobian (kx4) and joints ``q``."""
        n_joints = len(self.limits.names)
        error = as_finite_array("feature error", error, (None,), ControlLawError)
        jacobian = as_finite_array("total Jacobian", jacobian, (error.size, n_joints), ControlLawError)
        q = as_finite_array("joint positions", q, (n_joints,), ControlLawError)
        if not np.isfinite(period) or period <= 0.0:
            raise ControlLawError(f"control period must be positive, got {period}")
        task = -self.gain * error
        for name, term in (("target feature velocity", target_feature_velocity), ("integral term", integral_term)):
            if term is not None:
                task = task - as_finite_array(name, term, (error.size,), ControlLawError)
        velocity, held = self._solve_within_position_limits(jacobian, task, q, period)
        velocity, scale = self.limits.scale_into_velocity(velocity)
        return JointCommand(velocity=velocity, error_norm=float(np.linalg.norm(error)),
                            condition_number=condition_number(jacobian), velocity_scale=float(scale),
                            position_limited=tuple(self.limits.names[i] for i in np.flatnonzero(held)))

    def _solve_within_position_limits(self, jacobian: np.ndarray, task: np.ndarray, q: np.ndarray,
                                      period: float) -> tuple[np.ndarray, np.ndarray]:
        lower, upper = self.limits.velocity_bounds_for_positions(q, period)
        held = np.zeros(q.size, dtype=bool)
        velocity = np.zeros(q.size)
        for _ in range(q.size):
            free = ~held
            residual = task - jacobian[:, held] @ velocity[held]
            velocity[free] = damped_pseudo_inverse(jacobian[:, free], self.damping, self.rcond) @ residual
            crossing = free & ((velocity < lower) | (velocity > upper))
            if not crossing.any():
                break
            velocity[crossing] = np.clip(velocity[crossing], lower[crossing], upper[crossing])
            held |= crossing
            if held.all():
                break
        return np.clip(velocity, lower, upper), held


class ErrorIntegral:
    """The integral term of Eq. 31, ``mu * sum_i e_i dt_i`` (px/s), with anti-windup.

    The paper's sum has no ``dt``; weighting by the period makes ``mu`` (1/s^2) independent of the frame
    rate. Anti-windup: nothing is added while the last command was clamped by a limit (conditional
    integration), each component is clamped to ``+-limit`` px/s, and the sum restarts when the error
    vector changes size (another mode or target) or the servo stops.
    """

    def __init__(self, gain: float, limit: float) -> None:
        if not np.isfinite(gain) or gain < 0.0 or not np.isfinite(limit) or limit <= 0.0:
            raise ControlLawError(f"integral gain must be >= 0 and its limit > 0, got {gain}, {limit}")
        self.gain, self.limit = gain, limit
        self._sum: np.ndarray | None = None

    def term(self, size: int) -> np.ndarray | None:
        """The term for an error of ``size`` components (None when off or restarting)."""
        if self.gain == 0.0 or self._sum is None or self._sum.size != size:
            return None
        return np.clip(self.gain * self._sum, -self.limit, self.limit)

    def add(self, error: np.ndarray, period: float, limited: bool) -> None:
        """Fold in this step's error unless the command was limited."""
        if self.gain == 0.0:
            return
        if self._sum is None or self._sum.size != error.size:
            self._sum = np.zeros(error.size)
        if not limited:
            self._sum = np.clip(self._sum + error * period, -self.limit / self.gain, self.limit / self.gain)

    def reset(self) -> None:
        """Forget the sum."""
        self._sum = None
