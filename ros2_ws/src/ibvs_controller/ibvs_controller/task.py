"""The pick-and-place task around the servo law: a small state machine, no ROS.

States (published): IDLE -> SERVOING -> CONVERGED -> GRASP -> PLACE -> IDLE; LOST while the target's
features are not all seen (zero command, back to SERVOING when they return); FAULT on bad input.
GRASP: move the tool by ``grasp_offset`` (flange frame: the servo set-point has the part under the camera
rig, so the tool moves over it by the rig's offset and descends by the offset's z, blind), switch the
suction on, lift back. PLACE: move in joint space to the taught approach ``place_joints`` (coarse), switch
the tracker to the fixture's marker and servo on it to the place set-point (fine), descend, release, lift.
Joint-space moves are proportional and scaled into the joint velocity limits.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scara_description.kinematics import ScaraKinematics, UnreachablePoseError
from scara_description.transforms import homogeneous

STATES = ("IDLE", "SERVOING", "CONVERGED", "GRASP", "PLACE", "LOST", "FAULT")
QUILL = 2


@dataclass
class TaskSettings:
    """Convergence and motion parameters of the task."""

    converge_px: float = 1.5
    converge_hold_s: float = 0.3
    auto_grasp: bool = False
    grasp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    place_joints: tuple[float, ...] = ()
    move_gain: float = 2.0
    move_tolerance: float = 0.002


@dataclass
class Task:
    """Which state the task is in and what the next joint-space target is."""

    settings: TaskSettings
    state: str = "IDLE"
    phase: str = ""
    converged_since: float | None = None
    target: np.ndarray | None = None
    suction_request: bool | None = None
    history: list[str] = field(default_factory=list)

    def set_state(self, state: str, phase: str = "") -> None:
        """Enter a state (and a phase of GRASP / PLACE)."""
        if (state, phase) != (self.state, self.phase):
            self.history.append(f"{state}{':' + phase if phase else ''}")
        self.state, self.phase = state, phase

    def enable(self, on: bool) -> None:
        """Start servoing, or stop everything (IDLE)."""
        self.converged_since = None
        self.target = None
        self.set_state("SERVOING" if on else "IDLE")

    def on_servo_error(self, max_point_error_px: float, now: float) -> bool:
        """Track convergence; True once every feature has stayed within ``converge_px`` for ``converge_hold_s``."""
        if max_point_error_px >= self.settings.converge_px:
            self.converged_since = None
            return False
        if self.converged_since is None:
            self.converged_since = now
        return now - self.converged_since >= self.settings.converge_hold_s

    def begin_place_servo(self) -> None:
        """The tracker now sees the fixture's marker: servo on the place set-point."""
        self.converged_since = None
        self.set_state("PLACE", "servo")

    def begin_place_descent(self, q: np.ndarray) -> None:
        """Converged above the fixture: descend by the grasp descent."""
        self.target = q.copy()
        self.target[QUILL] += self.descent
        self.set_state("PLACE", "descend")

    @property
    def descent(self) -> float:
        """Quill travel from the servo height to the grasp (m)."""
        return float(self.settings.grasp_offset[2])

    def begin_grasp(self, q: np.ndarray, kinematics: ScaraKinematics) -> None:
        """From CONVERGED: the joints that put the tool ``grasp_offset`` (flange frame) away from here."""
        flange = kinematics.forward(q)
        grasp = flange @ homogeneous(np.eye(3), np.array(self.settings.grasp_offset, dtype=float))
        yaw = float(np.arctan2(flange[1, 0], flange[0, 0]))
        try:
            target = kinematics.inverse(grasp[:3, 3], yaw, elbow_up=bool(q[1] >= 0.0))
        except UnreachablePoseError as exc:
            self.set_state("FAULT", f"grasp unreachable: {exc}")
            return
        target[3] = q[3] + (target[3] - q[3] + np.pi) % (2 * np.pi) - np.pi
        self.target = target
        self.set_state("GRASP", "descend")

    def joint_move(self, q: np.ndarray, velocity_limits: np.ndarray) -> tuple[np.ndarray, bool]:
        """Velocity toward the joint target (scaled into the limits) and whether it is reached."""
        delta = self.target - q
        reached = bool(np.abs(delta).max() < self.settings.move_tolerance)
        velocity = self.settings.move_gain * delta
        ratio = np.max(np.abs(velocity) / velocity_limits)
        return (velocity / ratio if ratio > 1.0 else velocity), reached

    def advance(self, q: np.ndarray) -> None:
        """The next phase once a joint-space move has reached its target."""
        if (self.state, self.phase) == ("GRASP", "descend"):
            self.suction_request = True
            self.set_state("GRASP", "grip")
        elif (self.state, self.phase) == ("GRASP", "lift"):
            self.target = np.array(self.settings.place_joints, dtype=float)
            self.set_state("PLACE", "move")
        elif (self.state, self.phase) == ("PLACE", "move"):
            self.target = None
            self.set_state("PLACE", "switch")
        elif (self.state, self.phase) == ("PLACE", "descend"):
            self.suction_request = False
            self.set_state("PLACE", "release")
        elif (self.state, self.phase) == ("PLACE", "lift"):
            self.target = None
            self.set_state("IDLE", "done")

    def on_suction(self, held: bool, q: np.ndarray) -> None:
        """The driver answered a suction request: lift after grip/release (FAULT if nothing was gripped)."""
        self.suction_request = None
        if self.phase == "grip":
            if not held:
                self.set_state("FAULT", "nothing gripped")
                return
            self.target = q.copy()
            self.target[QUILL] -= self.descent
            self.set_state("GRASP", "lift")
        elif self.phase == "release":
            self.target = q.copy()
            self.target[QUILL] -= self.descent
            self.set_state("PLACE", "lift")
