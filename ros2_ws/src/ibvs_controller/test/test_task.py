"""The pick-and-place state machine, driven frame by frame through ``Task.step`` without ROS."""
import numpy as np
import pytest

from ibvs_controller.control_law import JointCommand
from ibvs_controller.grasp import PartObservation
from ibvs_controller.servo import ServoStep
from ibvs_controller.setpoint import SetPoint, SetPointError
from ibvs_controller.task import QUILL, SetSuction, SwitchTarget, Task, TaskInputs, TaskSettings, TaskState
from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import homogeneous, rot_z

KIN = ScaraKinematics()
PLACE_JOINTS = (0.5, 0.5, 0.02, 0.0)
SETPOINT = SetPoint(np.zeros((4, 2)), np.zeros((4, 2)), np.ones((4, 3)), "aruco")
PLACE_SETPOINT = SetPoint(np.ones((4, 2)), np.ones((4, 2)), np.ones((4, 3)), "aruco")
PERIOD = 1.0 / 30.0


class World:
    """A robot that integrates the commanded joint velocity, and a servo whose error the test sets."""

    def __init__(self, task: Task) -> None:
        self.task, self.q, self.now = task, np.array([0.3, 1.2, 0.02, 0.3]), 10.0
        self.error_px, self.usable, self.servoed_on, self.servo_velocity = 20.0, True, [], 0.01
        self.part_start, self.part_velocity = np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2)
        self.residual = np.zeros(4)

    def part(self) -> PartObservation:
        """The part's exact pose and planar velocity now (it moves at ``part_velocity``)."""
        return PartObservation(self.now, PartObservation(10.0, self.part_start, self.part_velocity).at(self.now),
                               self.part_velocity)

    def servo(self, setpoint: SetPoint) -> ServoStep:
        self.servoed_on.append(setpoint)
        command = JointCommand(np.full(4, self.servo_velocity), self.error_px, 1.0, 1.0, ())
        return ServoStep(command=command, error=np.zeros(16), max_point_error_px=self.error_px,
                         mean_point_error_px=self.error_px, gain=1.0, joint_residual=self.residual.copy())

    def frame(self):
        self.seen_from = self.q.copy()
        inputs = TaskInputs(now=self.now, q=self.q.copy(), features_usable=self.usable, ready=True, part=self.part())
        step = self.task.step(inputs, self.servo)
        self.q = self.q + step.command * PERIOD
        self.now += PERIOD
        return step

    def until(self, condition, frames=2000):
        for _ in range(frames):
            step = self.frame()
            if condition(step):
                return step
        raise AssertionError(f"not reached; task at {self.task.status}, history {self.task.history}")


def make_task(**settings) -> Task:
    defaults = dict(converge_px=1.0, converge_hold_s=0.2, auto_grasp=True, grasp_offset=(0.0, 0.06, 0.05),
                    place_joints=PLACE_JOINTS)
    return Task(TaskSettings(**(defaults | settings)), kinematics=KIN, pick_setpoint=SETPOINT,
                place_setpoint=PLACE_SETPOINT)


def test_enable_needs_a_pick_setpoint_and_idle_gives_zero():
    task = Task(TaskSettings(), kinematics=KIN)
    assert task.enable(True) == (False, "no set-point: teach one or give setpoint_file")
    assert task.state == TaskState.IDLE
    world = World(task)
    assert not world.frame().command.any()
    task.pick_setpoint = SETPOINT
    assert task.enable(True) == (True, "SERVOING")


def test_the_whole_task_runs_in_order_with_its_service_requests():
    task = make_task()
    world = World(task)
    task.enable(True)
    step = world.frame()
    assert step.servo is not None and step.servo_active and step.command.any()
    assert world.servoed_on[-1] is SETPOINT
    world.error_px = 0.5
    world.until(lambda s: task.state == TaskState.CONVERGED)
    world.until(lambda s: task.state == TaskState.GRASP)
    start = world.q.copy()
    grip = world.until(lambda s: s.request is not None)
    assert grip.request == SetSuction(True) and task.status == "GRASP:grip"
    moved = np.linalg.inv(KIN.forward(start)) @ KIN.forward(world.q)
    np.testing.assert_allclose(moved[:3, 3], [0.0, 0.06, 0.05], atol=3e-3)
    assert world.frame().request == SetSuction(True), "the request stays out until it is answered"
    task.answer(SetSuction(True), True, world.now, world.q)
    assert task.status == "GRASP:lift"
    switch = world.until(lambda s: s.request is not None)
    assert switch.request == SwitchTarget(fixture=True) and task.status == "PLACE:switch"
    np.testing.assert_allclose(world.q, PLACE_JOINTS, atol=3e-3)
    task.answer(SwitchTarget(fixture=True), True, world.now, world.q)
    assert task.status == "PLACE:servo"
    settling = world.frame()
    assert not settling.command.any() and settling.servo is None, "no servo while the tracker settles"
    world.error_px = 20.0
    world.until(lambda s: s.servo is not None)
    assert world.servoed_on[-1] is PLACE_SETPOINT
    world.error_px = 0.5
    release = world.until(lambda s: s.request is not None)
    assert release.request == SetSuction(False) and task.status == "PLACE:release"
    task.answer(SetSuction(False), True, world.now, world.q)
    world.until(lambda s: task.state == TaskState.IDLE)
    assert task.status == "IDLE:done"
    back = world.frame()
    assert back.request == SwitchTarget(fixture=False), "the tracker is switched back to the part's marker"
    task.answer(SwitchTarget(fixture=False), True, world.now, world.q)
    assert world.frame().request is None
    assert task.history == ["SERVOING", "CONVERGED", "GRASP:descend", "GRASP:grip", "GRASP:lift", "PLACE:move",
                            "PLACE:switch", "PLACE:servo", "PLACE:descend", "PLACE:release", "PLACE:lift", "IDLE:done"]


def test_a_lost_target_stops_the_robot_and_servoing_resumes_when_it_returns():
    task = make_task(auto_grasp=False)
    world = World(task)
    task.enable(True)
    world.usable = False
    first, second = world.frame(), world.frame()
    assert task.state == TaskState.LOST and first.lost and not second.lost, "one loss is counted once"
    assert not first.command.any() and not first.servo_active
    world.usable = True
    assert world.frame().command.any() and task.state == TaskState.SERVOING


def test_the_grasp_is_planned_from_where_the_setpoint_is_met():
    task = make_task()
    world = World(task)
    task.enable(True)
    world.error_px, world.servo_velocity = 0.5, 0.0
    world.residual = np.array([0.003, -0.002, 0.0, 0.01])
    world.until(lambda s: task.state == TaskState.GRASP)
    expected = KIN.forward(world.seen_from + world.residual) @ homogeneous(np.eye(3), np.array(task.settings.grasp_offset))
    np.testing.assert_allclose(task.approach.goal(world.now - PERIOD), expected, atol=1e-9)


def servo_result(error_px: float, residual: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)) -> ServoStep:
    command = JointCommand(np.zeros(4), error_px, 1.0, 1.0, ())
    return ServoStep(command=command, error=np.zeros(16), max_point_error_px=error_px, mean_point_error_px=error_px,
                     gain=1.0, joint_residual=np.array(residual))


def test_convergence_needs_the_error_held_below_the_bound_and_averages_where_the_setpoint_is_met():
    task = make_task(auto_grasp=False)
    task.enable(True)
    q = np.array([0.3, 1.2, 0.02, 0.3])
    assert not task.on_servo_step(servo_result(0.5, (9.0, 9.0, 9.0, 9.0)), q, 10.0)
    assert not task.on_servo_step(servo_result(1.2), q, 10.1)
    assert not task.on_servo_step(servo_result(0.5, (0.01, 0.0, 0.0, -0.02)), q, 10.2)
    assert task.on_servo_step(servo_result(0.5, (0.03, 0.0, 0.0, 0.0)), q + 0.01, 10.45)
    np.testing.assert_allclose(task.converged_joints, q + np.array([0.025, 0.005, 0.005, -0.005]))


def test_a_refused_marker_switch_a_failed_grip_and_a_missing_place_setpoint_are_faults():
    task = make_task()
    task.state, task.phase = TaskState.PLACE, "switch"
    task.answer(SwitchTarget(fixture=True), False, 0.0, np.zeros(4))
    assert task.status == "FAULT:the tracker refused to follow the fixture"
    task = make_task()
    world = World(task)
    task.enable(True)
    task.state = TaskState.CONVERGED
    world.until(lambda s: s.request is not None)
    task.answer(SetSuction(True), False, world.now, world.q)
    assert task.status == "FAULT:nothing gripped"
    task = make_task()
    task.place_setpoint = None
    task.begin_place_servo()
    with pytest.raises(SetPointError, match="placing"):
        World(task).frame()
    task.on_bad_input()
    assert task.status == "FAULT:bad input"


@pytest.mark.parametrize("velocity", [(0.0, 0.0), (0.02, -0.015), (-0.01, 0.02)])
def test_the_tool_catches_a_moving_part_and_grips_while_following_it(velocity):
    task = make_task()
    world = World(task)
    world.part_velocity = np.array(velocity)
    task.enable(True)
    task.state = TaskState.CONVERGED
    start = world.q.copy()
    goal_on_part = np.linalg.inv(homogeneous(rot_z(world.part_start[3]), world.part_start[:3])) @ \
        KIN.forward(start) @ homogeneous(np.eye(3), np.array([0.0, 0.06, 0.05]))
    began = world.now
    grip = world.until(lambda s: s.request is not None, frames=120)
    assert grip.request == SetSuction(True) and world.now - began < 1.5
    part = world.part().pose
    on_part = np.linalg.inv(homogeneous(rot_z(part[3]), part[:3])) @ KIN.forward(world.q)
    np.testing.assert_allclose(on_part[:3, 3], goal_on_part[:3, 3], atol=2e-3)
    for _ in range(5):
        following = world.frame()
        assert following.request == SetSuction(True)
        assert np.linalg.norm(following.command[[0, 1, 3]]) > 0.0 or not np.any(velocity)


def test_commands_start_and_stop_within_the_acceleration_limits():
    task = make_task()
    world = World(task)
    world.servo_velocity = 1.0
    task.enable(True)
    previous = np.zeros(4)
    for _ in range(10):
        step = world.frame()
        assert np.all(np.abs(step.command - previous) <= KIN.acceleration_limits * PERIOD + 1e-12)
        previous = step.command
    task.on_bad_input()
    braking = world.frame()
    assert braking.acceleration_limited and braking.command.any()
    assert np.all(np.abs(braking.command - previous) <= KIN.acceleration_limits * PERIOD + 1e-12)


def test_an_unreachable_grasp_is_a_fault_and_disable_stops_everything():
    task = make_task(grasp_offset=(0.0, 5.0, 0.05))
    task.enable(True)
    task.state = TaskState.CONVERGED
    World(task).frame()
    assert task.state == TaskState.FAULT and task.phase.startswith("grasp unreachable")
    task.enable(False)
    assert task.status == "IDLE" and task.target is None


def test_enable_at_enables_once_at_the_first_frame_at_or_after_its_time():
    task = make_task(auto_grasp=False, enable_at_s=10.05)
    world = World(task)
    world.frame()
    world.frame()
    assert task.state == TaskState.IDLE, "frames at 10.0 and 10.033 s: not yet"
    assert world.frame().command.any() and task.history == ["SERVOING"], "the frame at 10.067 s servoes"
    task.enable(False)
    world.frame()
    assert task.state == TaskState.IDLE, "once only: a later disable holds"


@pytest.mark.parametrize("second_grip_holds", [False, True])
def test_a_grip_that_holds_nothing_lifts_servoes_again_and_retries_until_its_attempts_are_spent(second_grip_holds):
    task = make_task(grasp_attempts=2)
    world = World(task)
    world.error_px, world.servo_velocity = 0.5, 0.0
    over_the_part = world.q.copy()
    task.enable(True)
    world.until(lambda s: s.request == SetSuction(True))
    gripped_at = world.q.copy()
    task.answer(SetSuction(True), False, world.now, world.q)
    assert task.status == "GRASP:retry"
    assert task.target[QUILL] == pytest.approx(gripped_at[QUILL] - task.descent), "lifts by the descent"
    world.until(lambda s: task.state == TaskState.SERVOING)
    world.q = over_the_part.copy()
    world.until(lambda s: s.request == SetSuction(True))
    assert task.history == ["SERVOING", "CONVERGED", "GRASP:descend", "GRASP:grip", "GRASP:retry", "SERVOING",
                            "CONVERGED", "GRASP:descend", "GRASP:grip"]
    task.answer(SetSuction(True), second_grip_holds, world.now, world.q)
    assert task.status == ("GRASP:lift" if second_grip_holds else "FAULT:nothing gripped"), \
        "a second grip that holds goes on to place; one that holds nothing was the last attempt"


class GrippingWorld(World):
    """A world whose suction holds the part ``grip_errors[k]`` (m, base x) off the tool at the k-th grip,
    carries it with the flange and leaves it where it is released; in PLACE:check the rig is over the resting
    part at once (the grasp offset away from its grasp pose, at the height it is at), but for the joints
    ``check_stop`` (where the servo stopped inside its band); the task's requests are answered."""

    def __init__(self, task: Task, grip_errors: list[float]) -> None:
        super().__init__(task)
        self.error_px, self.servo_velocity = 0.5, 0.0
        self.grip_errors, self.held, self.resting = list(grip_errors), None, None
        self.part_to_grasp = None
        self.check_stop = np.zeros(4)

    def part(self) -> PartObservation:
        if self.held is not None:
            pose = KIN.forward(self.q) @ self.held
        elif self.resting is not None:
            pose = self.resting
        else:
            return super().part()
        return PartObservation(self.now, np.array([*pose[:3, 3], np.arctan2(pose[1, 0], pose[0, 0])]), np.zeros(2))

    def frame(self):
        if self.resting is not None and self.task.phase == "check":
            offset = homogeneous(np.eye(3), np.array(self.task.settings.grasp_offset))
            over = self.resting @ self.part_to_grasp @ np.linalg.inv(offset)
            over[2, 3] = KIN.forward(self.q)[2, 3]
            self.q = KIN.inverse(over[:3, 3], float(np.arctan2(over[1, 0], over[0, 0])), elbow_up=True) + \
                self.check_stop
        step = super().frame()
        if isinstance(step.request, SetSuction):
            if step.request.on:
                part = self.part().pose
                exact = homogeneous(rot_z(part[3]), part[:3])
                self.part_to_grasp = np.linalg.inv(exact) @ KIN.forward(self.q)
                self.held = np.linalg.inv(KIN.forward(self.q)) @ exact @ homogeneous(
                    np.eye(3), [self.grip_errors.pop(0), 0.0, 0.0])
            else:
                self.resting, self.held = KIN.forward(self.q) @ self.held, None
            self.task.answer(step.request, True, self.now, self.q)
        elif isinstance(step.request, SwitchTarget):
            self.task.answer(step.request, True, self.now, self.q)
        return step


@pytest.mark.parametrize("grip_errors, place_attempts, outcome, placements", [
    ([0.0004], 2, "IDLE:done", 1),
    ([0.003, 0.0], 2, "IDLE:done", 2),
    ([0.003, 0.0], 1, "FAULT:placed 3.0 mm", 1),
    ([0.003, 0.002], 2, "FAULT:placed 2.0 mm", 2),
])
def test_the_place_check_picks_a_part_placed_off_again_until_its_placements_are_spent(
        grip_errors, place_attempts, outcome, placements):
    task = make_task(place_check_tolerance=0.001, place_attempts=place_attempts)
    world = GrippingWorld(task, grip_errors)
    task.enable(True)
    world.until(lambda s: task.state in (TaskState.IDLE, TaskState.FAULT), frames=6000)
    assert task.status.startswith(outcome) and task.place_attempts_made == placements, task.status
    distance, yaw = task.placement_error
    assert distance == pytest.approx(grip_errors[placements - 1], abs=1e-6) and yaw == pytest.approx(0.0, abs=1e-6)
    look = task.history.index("PLACE:look")
    assert task.history[:look + 2] == ["SERVOING", "CONVERGED", "GRASP:descend", "GRASP:grip", "GRASP:lift",
                                       "PLACE:move", "PLACE:switch", "PLACE:servo", "PLACE:descend",
                                       "PLACE:release", "PLACE:lift", "PLACE:look", "PLACE:check"]
    if placements == 2:
        assert task.history[look + 2:look + 6] == ["GRASP:descend", "GRASP:grip", "GRASP:lift", "PLACE:move"]
    if outcome == "IDLE:done":
        assert not task.tracker_on_fixture and world.frame().request is None


def test_the_place_checks_re_pick_takes_the_part_as_at_rest_the_first_grasp_follows_it():
    task = make_task(place_check_tolerance=0.001, place_attempts=2)
    world = GrippingWorld(task, [0.003, 0.0])
    task.enable(True)
    world.until(lambda s: task.approach is not None)
    assert not task.approach.at_rest, "the first grasp follows a part that may move"
    world.until(lambda s: task.history.count("GRASP:descend") == 2, frames=6000)
    assert task.approach is not None and task.approach.at_rest, "the part the check found was just put down"


def test_the_place_check_also_measures_the_yaw_and_is_off_without_a_tolerance():
    task = make_task(place_check_tolerance=0.001, place_attempts=1)
    world = GrippingWorld(task, [0.0])
    task.enable(True)
    world.until(lambda s: task.status == "PLACE:check", frames=6000)
    world.resting = world.resting @ homogeneous(rot_z(np.radians(3.0)), np.zeros(3))
    world.until(lambda s: task.state in (TaskState.IDLE, TaskState.FAULT), frames=600)
    assert task.status.startswith("FAULT:placed") and task.status.endswith(" mm, 3.0 deg off")
    assert task.placement_error[1] == pytest.approx(np.radians(3.0))
    unchecked = make_task()
    world = GrippingWorld(unchecked, [0.003])
    unchecked.enable(True)
    world.until(lambda s: unchecked.state in (TaskState.IDLE, TaskState.FAULT), frames=6000)
    assert unchecked.status == "IDLE:done" and "PLACE:look" not in unchecked.history


@pytest.mark.parametrize("residual_reported, outcome", [(True, "IDLE:done"), (False, "FAULT:placed")])
def test_the_place_check_measures_where_the_setpoint_is_met_not_where_the_servo_stopped(residual_reported, outcome):
    task = make_task(place_check_tolerance=0.001, place_attempts=1)
    world = GrippingWorld(task, [0.0])
    task.enable(True)
    world.until(lambda s: task.status == "PLACE:check", frames=6000)
    world.check_stop = np.array([0.004, -0.004, 0.0, 0.02])
    world.residual = -world.check_stop if residual_reported else np.zeros(4)
    world.until(lambda s: task.state in (TaskState.IDLE, TaskState.FAULT), frames=600)
    assert task.status.startswith(outcome), task.status
    distance, yaw = task.placement_error
    assert (distance < 1e-6 and yaw < 1e-6) == residual_reported


def test_a_place_check_that_never_sees_the_part_ends_unchecked_after_its_timeout():
    task = make_task(place_check_tolerance=0.001, place_check_timeout_s=1.0)
    world = GrippingWorld(task, [0.0])
    task.enable(True)
    world.until(lambda s: task.status == "PLACE:check", frames=6000)
    world.usable = False
    world.until(lambda s: task.state == TaskState.IDLE, frames=60)
    assert task.status == "IDLE:done, unchecked" and task.placement_error is None


def test_a_place_descent_that_stalls_above_the_place_height_releases_there_and_the_check_finds_it():
    task = make_task(place_check_tolerance=0.001, place_stall_s=0.5)
    world = GrippingWorld(task, [0.004, 0.0])
    task.enable(True)
    world.until(lambda s: task.status == "PLACE:descend", frames=6000)
    blocked_at = world.q[QUILL] + 0.5 * task.descent
    stalled = world.until(lambda s: world.q[QUILL] >= blocked_at, frames=300)
    assert stalled.command[QUILL] > 0.0
    began = world.now
    for _ in range(300):
        world.frame()
        world.q[QUILL] = min(world.q[QUILL], blocked_at)
        if task.status != "PLACE:descend":
            break
    assert task.status == "PLACE:release" and 0.5 <= world.now - began <= 0.6
    world.until(lambda s: task.state in (TaskState.IDLE, TaskState.FAULT), frames=6000)
    assert task.status == "IDLE:done" and task.place_attempts_made == 2


@pytest.mark.parametrize("joint, travel", [(0, 0.5), (1, -0.8), (2, 0.05), (3, 1.5)])
def test_a_joint_space_move_is_near_time_optimal_within_the_limits_and_does_not_overshoot(joint, travel):
    """The trapezoid at the velocity and acceleration limits is the fastest move; the law brakes at 0.8 of
    the acceleration limit and ends proportionally, at 30 Hz."""
    task = make_task()
    world = World(task)
    task.enable(True)
    task.set_state(TaskState.PLACE, "move")
    task.target = world.q.copy()
    task.target[joint] += travel
    v, a = KIN.velocity_limits[joint], KIN.acceleration_limits[joint]
    fastest = abs(travel) / v + v / a if abs(travel) > v * v / a else 2.0 * np.sqrt(abs(travel) / a)
    began, previous, furthest = world.now, np.zeros(4), 0.0
    while task.status == "PLACE:move":
        step = world.frame()
        assert np.all(np.abs(step.command) <= KIN.velocity_limits + 1e-12)
        assert np.all(np.abs(step.command - previous) <= KIN.acceleration_limits * PERIOD + 1e-12)
        previous = step.command
        furthest = max(furthest, np.sign(travel) * (world.q[joint] - task.target[joint]) if task.target is not None
                       else furthest)
        assert world.now - began < 3.0 * fastest + 0.5
    assert world.now - began < 1.45 * fastest + 0.1, (world.now - began, fastest)
    assert furthest < task.settings.move_tolerance
