"""The pick-and-place task around the servo law: a pure state machine, no ROS.

States (published as ``STATE`` or ``STATE:phase``): IDLE -> SERVOING -> CONVERGED -> GRASP -> PLACE -> IDLE;
LOST while the target's features are not all usable (zero command, back to SERVOING when they return);
FAULT on bad input.

"Converged" means every feature within ``converge_px`` for ``converge_hold_s``; the pose the task takes from
a convergence is not the joints where the servo stopped but where each frame's error says the set-point is
met (the joints the image was seen from plus the servo step's ``joint_residual``, ``-J_T^+ e``): at 320x240
the band's 1.5 px are ~1.3 mm at the set-point depth (and yaw errors of 1 deg were seen), as much as the place
check's tolerance.

- GRASP: the tool follows the part (moving or not) to the pose ``grasp_offset`` away from the converged one
  (flange frame: the servo set-point has the part under the camera rig, so the tool moves over it by the
  rig's offset and descends by the offset's z) with :class:`~ibvs_controller.grasp.GraspApproach`, switches
  the suction on while still following, and lifts back. When the suction finds nothing (a moving part that
  changed its motion while out of view), it lifts back to the servo height (``GRASP:retry``) and servoes on
  the part again, up to ``grasp_attempts`` attempts in all; then FAULT.
- PLACE: move in joint space to the taught approach ``place_joints`` (coarse), switch the tracker to the
  fixture's marker (whatever the part's target model) and servo on it to the place set-point (fine),
  descend, release, lift; then switch the tracker back to the part. A descent that stalls above the place
  height (``place_stall_s`` without progress) releases there.
- PLACE:look / PLACE:check (with ``place_check_tolerance`` > 0): after the lift, move the rig back over
  where the part was released (the grasp offset undone), switch the tracker to the part and servo on it with
  the pick set-point. Once converged, a grasp from there would put the tool over the part: when that is
  further than the tolerances from where the tool released it (a grip off the part's centre, which the tool
  hides from the cameras while it holds it), the part is picked again, as a part at rest (the goal where
  the check converged, not followed), and placed again, up to ``place_attempts`` placements in all; then
  FAULT. A check that has not converged on the part ``place_check_timeout_s`` after the switch (the part not
  seen) ends as before the check, in ``IDLE:done, unchecked``.

Joint-space moves run as fast as the joint velocity limits allow while every joint can brake to its target
within its acceleration limit, and proportionally near it (``joint_move``). :meth:`Task.step` is called
once per frame with what the node knows (:class:`TaskInputs`) and a function that computes the servo law
for a set-point; it returns the joint command and, where the task waits on a service, the request
(:class:`SwitchTarget`, :class:`SetSuction`) that the node sends and answers through :meth:`Task.answer`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np

from ibvs_controller.grasp import GraspApproach, GraspSettings, PartObservation
from ibvs_controller.servo import ServoStep
from ibvs_controller.setpoint import SetPoint, SetPointError
from scara_description.kinematics import JointLimits, ScaraKinematics, UnreachablePoseError
from scara_description.transforms import homogeneous, wrap_angle, yaw_of

QUILL = 2
STALL_PROGRESS = 2e-4  # m of quill travel that counts as progress toward the place height
MOVE_BRAKING = 0.8  # share of the acceleration limits a joint-space move plans to brake with


class TaskState(StrEnum):
    """The task's published states."""

    IDLE = "IDLE"
    SERVOING = "SERVOING"
    LOST = "LOST"
    CONVERGED = "CONVERGED"
    GRASP = "GRASP"
    PLACE = "PLACE"
    FAULT = "FAULT"


@dataclass(frozen=True)
class SwitchTarget:
    """Ask the feature tracker to follow the fixture's marker (``fixture``) or the part."""

    fixture: bool


@dataclass(frozen=True)
class SetSuction:
    """Switch the gripper's suction on or off."""

    on: bool


ServiceRequest = SwitchTarget | SetSuction


@dataclass
class TaskSettings:
    """Convergence, motion and marker parameters of the task."""

    converge_px: float = 1.5
    converge_hold_s: float = 0.3
    auto_grasp: bool = False
    grasp_attempts: int = 1
    grasp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    place_joints: tuple[float, ...] = ()
    switch_settle_s: float = 0.1
    enable_at_s: float = -1.0
    move_gain: float = 8.0
    move_tolerance: float = 0.002
    place_check_tolerance: float = 0.0
    place_check_yaw_tolerance: float = 0.0175
    place_attempts: int = 2
    place_check_timeout_s: float = 5.0
    place_stall_s: float = 0.5


@dataclass(frozen=True)
class TaskInputs:
    """What the node knows when a frame arrives; ``q_image`` are the joints when the image was taken (``None``:
    ``q``)."""

    now: float
    q: np.ndarray | None
    features_usable: bool
    ready: bool
    period: float = 1.0 / 30.0
    part: PartObservation | None = None
    max_gain: float = float("inf")
    q_image: np.ndarray | None = None

    @property
    def joints_seen_from(self) -> np.ndarray | None:
        """The joints the frame's features were seen from."""
        return self.q if self.q_image is None else self.q_image


@dataclass(frozen=True)
class TaskStep:
    """The task's answer to one frame."""

    command: np.ndarray
    request: ServiceRequest | None = None
    servo: ServoStep | None = None
    servo_active: bool = False
    lost: bool = False
    acceleration_limited: bool = False


def _zero(**kwargs: object) -> TaskStep:
    return TaskStep(command=np.zeros(4), **kwargs)


@dataclass
class Task:
    """Which state the task is in, its set-points and what the next joint-space target is."""

    settings: TaskSettings
    kinematics: ScaraKinematics = field(default_factory=ScaraKinematics)
    pick_setpoint: SetPoint | None = None
    place_setpoint: SetPoint | None = None
    state: TaskState = TaskState.IDLE
    phase: str = ""
    converged_since: float | None = None
    hold_joints: list[np.ndarray] = field(default_factory=list)
    target: np.ndarray | None = None
    suction_request: bool | None = None
    switched_at: float | None = None
    tracker_on_fixture: bool = False
    auto_enabled: bool = False
    history: list[str] = field(default_factory=list)
    last_command: np.ndarray = field(default_factory=lambda: np.zeros(4))
    approach: GraspApproach | None = None
    grasp_attempts_made: int = 0
    grasp_settings: GraspSettings = field(default_factory=GraspSettings)
    release_flange: np.ndarray | None = None
    closest_descent: tuple[float, float] | None = None
    place_attempts_made: int = 0
    placement_error: tuple[float, float] | None = None

    @property
    def status(self) -> str:
        """``STATE`` or ``STATE:phase``, as published."""
        return self.state.value + (f":{self.phase}" if self.phase else "")

    @property
    def servoing(self) -> bool:
        """Whether the servo law drives the robot now (on the part or on the fixture)."""
        return self.state in (TaskState.SERVOING, TaskState.CONVERGED) or \
            (self.state == TaskState.PLACE and self.phase in ("servo", "check"))

    @property
    def observes_part(self) -> bool:
        """Whether the task wants the part's measured pose (:class:`TaskInputs` ``part``) this frame."""
        return self.state in (TaskState.CONVERGED, TaskState.GRASP) or \
            (self.state, self.phase) == (TaskState.PLACE, "check")

    def set_state(self, state: TaskState, phase: str = "") -> None:
        """Enter a state (and a phase of GRASP / PLACE / FAULT)."""
        if (state, phase) != (self.state, self.phase):
            self.history.append(f"{state.value}{':' + phase if phase else ''}")
        self.state, self.phase = state, phase

    def enable(self, on: bool) -> tuple[bool, str]:
        """Start servoing, or stop everything (IDLE); refused without a pick set-point."""
        if on and self.pick_setpoint is None:
            return False, "no set-point: teach one or give setpoint_file"
        self.converged_since = None
        self.target = None
        self.approach = None
        self.suction_request = None
        self.grasp_attempts_made = 0
        self.release_flange = self.placement_error = None
        self.place_attempts_made = 0
        self.set_state(TaskState.SERVOING if on else TaskState.IDLE)
        return True, self.state.value

    def on_bad_input(self) -> None:
        """A malformed input while the task runs: FAULT (the node sends a zero command)."""
        if self.state != TaskState.IDLE:
            self.set_state(TaskState.FAULT, "bad input")

    def step(self, inputs: TaskInputs, servo: Callable[[SetPoint], ServoStep]) -> TaskStep:
        """The command for this frame: the servo law while servoing, joint-space moves in GRASP / PLACE,
        zero otherwise (and whenever a service request is outstanding), reached from the last command within
        the joint acceleration limits (a smooth start, and a controlled stop: a FAULT or IDLE still brakes at
        the limits). With ``enable_at_s`` the task enables itself once, at the first frame stamped at or after
        that time."""
        wanted = self._step(inputs, servo)
        limits = JointLimits.from_kinematics(self.kinematics)
        command, limited = limits.limit_acceleration(wanted.command, self.last_command, inputs.period)
        self.last_command = command
        return replace(wanted, command=command, acceleration_limited=limited)

    def _step(self, inputs: TaskInputs, servo: Callable[[SetPoint], ServoStep]) -> TaskStep:
        if not self.auto_enabled and 0.0 <= self.settings.enable_at_s <= inputs.now:
            self.auto_enabled = True
            self.enable(True)
        if self.state == TaskState.IDLE and self.tracker_on_fixture:
            return _zero(request=SwitchTarget(fixture=False))
        if self.state in (TaskState.IDLE, TaskState.FAULT) or inputs.q is None or not inputs.ready:
            return _zero()
        if (self.state, self.phase) == (TaskState.PLACE, "check") and self.tracker_on_fixture:
            return _zero(request=SwitchTarget(fixture=False))
        if self.state in (TaskState.SERVOING, TaskState.LOST, TaskState.CONVERGED) or self.servoing:
            return self._servo(inputs, servo)
        return self._motion(inputs)

    def _servo(self, inputs: TaskInputs, servo: Callable[[SetPoint], ServoStep]) -> TaskStep:
        placing = (self.state, self.phase) == (TaskState.PLACE, "servo")
        checking = (self.state, self.phase) == (TaskState.PLACE, "check")
        in_place = placing or checking
        setpoint = self.place_setpoint if placing else self.pick_setpoint
        if setpoint is None:
            raise SetPointError("no set-point" + (" for placing (place_setpoint_file)" if placing else
                                                   ": teach one (/ibvs/teach_setpoint) or give setpoint_file"))
        if in_place and inputs.now <= (self.switched_at or 0.0) + self.settings.switch_settle_s:
            return _zero(servo_active=True)
        if checking and inputs.now > self.switched_at + self.settings.place_check_timeout_s:
            self.set_state(TaskState.IDLE, "done, unchecked")
            return _zero()
        if not inputs.features_usable:
            lost = self.state != TaskState.LOST
            if not in_place:
                self.set_state(TaskState.LOST)
            return _zero(lost=lost, servo_active=in_place)
        if self.state == TaskState.LOST:
            self.set_state(TaskState.SERVOING)
        if self.state == TaskState.CONVERGED and self.settings.auto_grasp:
            self.begin_grasp(inputs.joints_seen_from + servo(setpoint).joint_residual, inputs.part)
            if self.approach is not None:
                return self._follow(inputs)
            return _zero()
        step = servo(setpoint)
        if self.on_servo_step(step, inputs.joints_seen_from, inputs.now):
            if placing:
                self.begin_place_descent(self.converged_joints)
            elif checking:
                self.check_placement(self.converged_joints, inputs.part)
            elif self.state == TaskState.SERVOING:
                self.set_state(TaskState.CONVERGED)
        return TaskStep(command=step.command.velocity, servo=step, servo_active=True)

    def _follow(self, inputs: TaskInputs) -> TaskStep:
        """GRASP:descend and GRASP:grip: follow the part; on reaching the grasp pose, ask for suction."""
        if inputs.part is not None:
            self.approach.observe(inputs.part)
        step = self.approach.step(inputs.now, inputs.q, inputs.max_gain, inputs.period, self.last_command)
        if self.phase == "descend" and step.reached:
            self.suction_request = True
            self.set_state(TaskState.GRASP, "grip")
        request = SetSuction(True) if self.phase == "grip" else None
        return TaskStep(command=step.velocity, request=request)

    def _motion(self, inputs: TaskInputs) -> TaskStep:
        if (self.state, self.phase) == (TaskState.PLACE, "switch"):
            return _zero(request=SwitchTarget(fixture=True))
        if self.state == TaskState.GRASP and self.phase in ("descend", "grip") and self.approach is not None:
            return self._follow(inputs)
        if self.suction_request is not None:
            return _zero(request=SetSuction(self.suction_request))
        if self.target is None:
            return _zero()
        velocity, reached = self.joint_move(inputs.q)
        if reached or self.touched_down(inputs.now, inputs.q):
            self.advance(inputs.q)
            return _zero()
        return TaskStep(command=velocity)

    def touched_down(self, now: float, q: np.ndarray) -> bool:
        """PLACE:descend: whether the quill has come no closer to its target for ``place_stall_s`` (the part
        rests on something above the place height, e.g. a fixture wall under a part gripped off its centre):
        then it releases there, and the place check finds the part off."""
        if (self.state, self.phase) != (TaskState.PLACE, "descend"):
            return False
        remaining = abs(float(self.target[QUILL] - q[QUILL]))
        if self.closest_descent is None or remaining < self.closest_descent[0] - STALL_PROGRESS:
            self.closest_descent = (remaining, now)
        return now - self.closest_descent[1] >= self.settings.place_stall_s

    def answer(self, request: ServiceRequest, success: bool, now: float, q: np.ndarray | None) -> None:
        """The node's service call for ``request`` has returned ``success``."""
        if isinstance(request, SetSuction):
            if self.suction_request == request.on and q is not None:
                self.on_suction(success if request.on else True, q)
            return
        if (self.state, self.phase) in ((TaskState.PLACE, "switch"), (TaskState.PLACE, "check")):
            if not success:
                self.set_state(TaskState.FAULT, f"the tracker refused to follow the "
                                                f"{'fixture' if request.fixture else 'part'}")
                return
            self.switched_at, self.tracker_on_fixture = now, request.fixture
            self.converged_since = None
            if request.fixture:
                self.begin_place_servo()
        elif self.state == TaskState.IDLE:
            self.tracker_on_fixture = False

    def on_servo_step(self, step: ServoStep, seen_from: np.ndarray, now: float) -> bool:
        """Track convergence; True once every feature has stayed within ``converge_px`` for ``converge_hold_s``.
        Each frame of the hold adds where it says the set-point is met (``seen_from`` plus the step's joint
        residual) to :attr:`converged_joints`."""
        if step.max_point_error_px >= self.settings.converge_px:
            self.converged_since = None
            return False
        if self.converged_since is None:
            self.converged_since, self.hold_joints = now, []
        self.hold_joints.append(seen_from + step.joint_residual)
        return now - self.converged_since >= self.settings.converge_hold_s

    @property
    def converged_joints(self) -> np.ndarray:
        """The joints that meet the set-point on a static target, averaged over the convergence hold: the
        servo stops anywhere inside its ``converge_px`` band, each frame's residual says where inside it."""
        return np.mean(self.hold_joints, axis=0)

    def begin_place_servo(self) -> None:
        """The tracker now sees the fixture's marker: servo on the place set-point."""
        self.converged_since = None
        self.set_state(TaskState.PLACE, "servo")

    def begin_place_descent(self, q: np.ndarray) -> None:
        """Converged above the fixture: descend by the grasp descent from ``q``, the :attr:`converged_joints`."""
        self.closest_descent = None
        self.target = q.copy()
        self.target[QUILL] += self.descent
        self.set_state(TaskState.PLACE, "descend")

    @property
    def descent(self) -> float:
        """Quill travel from the servo height to the grasp (m)."""
        return float(self.settings.grasp_offset[2])

    def begin_grasp(self, q: np.ndarray, part: PartObservation | None, at_rest: bool = False) -> None:
        """From CONVERGED: start following the part to the grasp pose (FAULT without a view of the part);
        ``at_rest``: the part was just put down, the goal stays where the convergence at ``q`` put it."""
        if part is None:
            self.set_state(TaskState.FAULT, "grasp: the part's pose is not measured")
            return
        approach = GraspApproach(self.kinematics, q, part, np.array(self.settings.grasp_offset, dtype=float),
                                 self.grasp_settings, at_rest=at_rest)
        goal = approach.goal(part.time)
        try:
            self.kinematics.inverse(goal[:3, 3], yaw_of(goal), elbow_up=bool(q[1] >= 0.0))
        except UnreachablePoseError as exc:
            self.set_state(TaskState.FAULT, f"grasp unreachable: {exc}")
            return
        self.approach = approach
        self.grasp_attempts_made += 1
        self.set_state(TaskState.GRASP, "descend")

    def check_placement(self, q: np.ndarray, part: PartObservation | None) -> None:
        """PLACE:check has converged on the placed part: where a grasp would now put the tool (the flange moved
        by ``grasp_offset``, as for the first grasp) against where the tool released it, in position and yaw.
        Done within ``place_check_tolerance`` and ``place_check_yaw_tolerance``; otherwise pick the part again
        while placements are left (then FAULT). The servo's convergence is the measurement: the static
        pick's accuracy, whatever offset the set-point teaches between the rig and the part: ``q`` are the
        :attr:`converged_joints`, where the set-point is met, not where inside its band the servo stopped."""
        grasp = self.kinematics.forward(q) @ homogeneous(np.eye(3), np.array(self.settings.grasp_offset, dtype=float))
        distance = float(np.linalg.norm(grasp[:2, 3] - self.release_flange[:2, 3]))
        yaw = abs(wrap_angle(yaw_of(grasp) - yaw_of(self.release_flange)))
        self.placement_error = (distance, yaw)
        if distance <= self.settings.place_check_tolerance and yaw <= self.settings.place_check_yaw_tolerance:
            self.set_state(TaskState.IDLE, "done")
        elif self.place_attempts_made >= self.settings.place_attempts:
            self.set_state(TaskState.FAULT, f"placed {1e3 * distance:.1f} mm, {np.degrees(yaw):.1f} deg off")
        else:
            self.grasp_attempts_made = 0
            self.begin_grasp(q, part, at_rest=True)

    def begin_place_check(self, q: np.ndarray) -> None:
        """After the lift from the fixture: move the rig back over where the part was released (the grasp
        offset undone in the flange frame), as it was over the part when it converged on it."""
        offset = np.array([*self.settings.grasp_offset[:2], 0.0])
        look = self.kinematics.forward(q) @ homogeneous(np.eye(3), -offset)
        try:
            self.target = self.kinematics.inverse(look[:3, 3], yaw_of(look),
                                                  elbow_up=bool(q[1] >= 0.0))
        except UnreachablePoseError as exc:
            self.set_state(TaskState.FAULT, f"place check unreachable: {exc}")
            return
        self.set_state(TaskState.PLACE, "look")

    def joint_move(self, q: np.ndarray) -> tuple[np.ndarray, bool]:
        """Velocity toward the joint target and whether it is reached: along the straight line in joint space,
        at ``move_gain`` times the remaining distance, but no faster than the velocity limits and than every
        joint can brake to the target at ``MOVE_BRAKING`` of its acceleration limit (``sqrt(2 b a d)``)."""
        delta = self.target - q
        distance = np.abs(delta)
        reached = bool(distance.max() < self.settings.move_tolerance)
        limits = JointLimits.from_kinematics(self.kinematics)
        moving = distance > 0.0
        rates = np.sqrt(2.0 * MOVE_BRAKING * limits.acceleration[moving] / distance[moving])
        rate = min(self.settings.move_gain, float(rates.min())) if moving.any() else 0.0
        velocity, _ = limits.scale_into_velocity(rate * delta)
        return velocity, reached

    def advance(self, q: np.ndarray) -> None:
        """The next phase once a joint-space move has reached its target."""
        if (self.state, self.phase) == (TaskState.GRASP, "lift"):
            self.target = np.array(self.settings.place_joints, dtype=float)
            self.set_state(TaskState.PLACE, "move")
        elif (self.state, self.phase) == (TaskState.GRASP, "retry"):
            self.target = None
            self.converged_since = None
            self.set_state(TaskState.SERVOING)
        elif (self.state, self.phase) == (TaskState.PLACE, "move"):
            self.target = None
            self.set_state(TaskState.PLACE, "switch")
        elif (self.state, self.phase) == (TaskState.PLACE, "descend"):
            self.suction_request = False
            self.place_attempts_made += 1
            self.release_flange = self.kinematics.forward(q)
            self.set_state(TaskState.PLACE, "release")
        elif (self.state, self.phase) == (TaskState.PLACE, "lift"):
            self.target = None
            if self.settings.place_check_tolerance > 0.0:
                self.begin_place_check(q)
            else:
                self.set_state(TaskState.IDLE, "done")
        elif (self.state, self.phase) == (TaskState.PLACE, "look"):
            self.target = None
            self.converged_since = None
            self.set_state(TaskState.PLACE, "check")

    def on_suction(self, held: bool, q: np.ndarray) -> None:
        """The driver answered a suction request: lift after grip/release; after a grip that held nothing, lift
        to servo and try again while attempts are left (then FAULT)."""
        self.suction_request = None
        if self.phase == "grip":
            self.approach = None
            if not held and self.grasp_attempts_made >= self.settings.grasp_attempts:
                self.set_state(TaskState.FAULT, "nothing gripped")
                return
            self.target = q.copy()
            self.target[QUILL] -= self.descent
            self.set_state(TaskState.GRASP, "lift" if held else "retry")
        elif self.phase == "release":
            servo_height = self.target[QUILL] - self.descent  # where the descent began (a stalled one stops short)
            self.target = q.copy()
            self.target[QUILL] = servo_height
            self.set_state(TaskState.PLACE, "lift")
