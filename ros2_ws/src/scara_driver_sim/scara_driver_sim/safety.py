"""The driver's safety layer, the same for every backend (PyBullet or serial hardware).

Every command passes :meth:`SafetyGate.submit` (validated or rejected with a reason, never half-used);
what the backend executes each period comes from :meth:`SafetyGate.output`: zero at once when e-stopped;
otherwise the last command (zero once the watchdog has expired) scaled into the velocity limits (direction
kept), reached from the previous output within the acceleration limits (a controlled stop after a watchdog
trip), and clipped so that no joint can cross a position limit within the period (a joint at a limit only
moves back).
"""
from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import JointLimits

ACCELERATION_TOLERANCE = 1.05


class CommandRejected(IbvsInputError):
    """A joint command is malformed and was not applied (the reason is the message)."""


def velocities_from_named(names: Sequence[str], velocities: Sequence[float],
                          joint_names: Sequence[str]) -> np.ndarray:
    """Velocities ordered as ``joint_names`` from a JointState-like (names, velocities) pair.

    All joints must be named exactly once; an empty name list means the velocities are in driver order.
    """
    velocities = np.asarray(velocities, dtype=float)
    if len(names) == 0:
        return velocities_from_array(velocities, len(joint_names))
    if len(names) != len(velocities):
        raise CommandRejected(f"{len(names)} joint names but {len(velocities)} velocities")
    unknown = sorted(set(names) - set(joint_names))
    if unknown:
        raise CommandRejected(f"unknown joint names {unknown}; this robot has {list(joint_names)}")
    if len(set(names)) != len(names) or set(names) != set(joint_names):
        raise CommandRejected(f"every joint must be commanded exactly once, got {list(names)}")
    ordered = np.array([velocities[list(names).index(name)] for name in joint_names])
    return velocities_from_array(ordered, len(joint_names))


def velocities_from_array(velocities: Sequence[float], joint_count: int) -> np.ndarray:
    """A plain velocity vector in driver order (ros2_control forward-command style), validated."""
    velocities = np.asarray(velocities, dtype=float)
    if velocities.shape != (joint_count,):
        raise CommandRejected(f"expected {joint_count} velocities, got {velocities.size}")
    if not np.all(np.isfinite(velocities)):
        raise CommandRejected(f"velocities contain NaN or inf: {velocities.tolist()}")
    return velocities


@dataclass
class SafetyCounters:
    """What the gate did, for /diagnostics."""

    accepted: int = 0
    rejected: int = 0
    watchdog_trips: int = 0
    velocity_clamps: int = 0
    acceleration_violations: int = 0
    out_of_order: int = 0
    position_clamps: int = 0
    last_rejection: str = ""


@dataclass
class SafetyGate:
    """Watchdog, e-stop latch, velocity, acceleration and position limits between commands and a backend.

    A command that changes faster than the acceleration limits allow since the previous one is applied
    (ramped) and counted in ``acceleration_violations``. A stamped command older than one already accepted
    (a late answer to an earlier frame) is dropped and counted in ``out_of_order``: a newer command is never
    replaced by an older one.

    Times are seconds on whatever clock the caller uses for the watchdog (steady clock in realtime mode,
    sim time in lockstep mode); ``max_command_age`` rejects commands whose stamp is that far from the
    caller's clock of stamps, in the past or the future (``None`` disables the check).
    """

    limits: JointLimits
    watchdog_timeout: float = 0.1
    max_command_age: float | None = 0.5
    counters: SafetyCounters = field(default_factory=SafetyCounters)

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._command = np.zeros(len(self.limits.names))
        self._output = np.zeros(len(self.limits.names))
        self._received_at: float | None = None
        self._last_stamp: float | None = None
        self._estopped = False
        self._watchdog_tripped = False

    @property
    def estopped(self) -> bool:
        """True while the e-stop latch is set."""
        return self._estopped

    def estop(self) -> None:
        """Latch the e-stop: zero velocity until :meth:`release_estop`; the pending command is dropped."""
        with self._lock:
            self._estopped = True
            self._command = np.zeros_like(self._command)
            self._output = np.zeros_like(self._command)

    def release_estop(self) -> None:
        """Release the latch; motion resumes only with a new command."""
        with self._lock:
            self._estopped = False
            self._received_at = None

    def clear_command(self) -> None:
        """Forget the current command (zero velocity until the next one) and the output's ramp (the robot was put
        at rest, e.g. by a sim reset); the e-stop latch is untouched."""
        with self._lock:
            self._command = np.zeros_like(self._command)
            self._output = np.zeros_like(self._command)
            self._received_at = None

    def reject(self, reason: str) -> None:
        """Count a command that failed validation before reaching the gate."""
        with self._lock:
            self.counters.rejected += 1
            self.counters.last_rejection = reason

    def check_stamp_age(self, stamp_age: float | None) -> None:
        """Raise :class:`CommandRejected` (and count it) for a stamp too old or too far in the future."""
        if stamp_age is None or self.max_command_age is None or abs(stamp_age) <= self.max_command_age:
            return
        kind = "stale" if stamp_age > 0 else "future"
        reason = f"{kind} command stamp: {abs(stamp_age):.3f} s off (limit {self.max_command_age:.3f} s)"
        self.reject(reason)
        raise CommandRejected(reason)

    def submit(self, velocities: np.ndarray, now: float, stamp_age: float | None = None,
               stamp: float | None = None) -> None:
        """Accept a validated command received at ``now`` (stamped ``stamp``, s, if it has one); raise
        :class:`CommandRejected` if its stamp is bad."""
        self.check_stamp_age(stamp_age)
        with self._lock:
            if stamp is not None and self._last_stamp is not None and stamp < self._last_stamp:
                self.counters.out_of_order += 1
                return
            self._last_stamp = stamp if stamp is not None else self._last_stamp
            self.counters.accepted += 1
            if self._estopped:
                return
            if self._received_at is not None and now > self._received_at:
                change = np.abs(np.asarray(velocities, dtype=float) - self._command)
                if np.any(change > ACCELERATION_TOLERANCE * self.limits.acceleration * (now - self._received_at)):
                    self.counters.acceleration_violations += 1
            self._command = np.array(velocities, dtype=float)
            self._received_at = now
            self._watchdog_tripped = False

    def output(self, q: np.ndarray, now: float, period: float) -> np.ndarray:
        """The velocity the backend must execute for the next ``period`` s at joint positions ``q``."""
        with self._lock:
            if self._estopped:
                return np.zeros_like(self._command)
            command = np.zeros_like(self._command) if self._received_at is None else self._command.copy()
            if self._received_at is not None and now - self._received_at > self.watchdog_timeout:
                if not self._watchdog_tripped:
                    self._watchdog_tripped = True
                    self.counters.watchdog_trips += 1
                command = np.zeros_like(self._command)
            previous = self._output
        command, scale = self.limits.scale_into_velocity(command)
        if scale < 1.0:
            self.counters.velocity_clamps += 1
        command, _ = self.limits.limit_acceleration(command, previous, period)
        lower, upper = self.limits.velocity_bounds_for_positions(np.asarray(q, dtype=float), period)
        clipped = np.clip(command, lower, upper)
        if np.any(clipped != command):
            self.counters.position_clamps += 1
        with self._lock:
            self._output = np.zeros_like(clipped) if self._estopped else clipped
        return self._output.copy()

    @property
    def watchdog_tripped(self) -> bool:
        """True when the last command has timed out (until the next command)."""
        return self._watchdog_tripped
