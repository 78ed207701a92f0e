"""The part's pose and velocity from its stereo features, and the approach that follows a moving part."""
import numpy as np
import pytest

from ibvs_controller.grasp import (
    GraspApproach,
    GraspSettings,
    PartObservation,
    frame_held_speed,
    frame_held_stop_distance,
    observe_part,
    part_velocity,
)
from ibvs_controller.kinematic_loop import ideal_features
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import homogeneous, rot_z

KIN = ScaraKinematics()
RIG = StereoRig()
Q = np.array([0.3, 1.2, 0.05, 0.2])
CORNERS = np.array([[-0.018, 0.018, 0.0], [0.018, 0.018, 0.0], [0.018, -0.018, 0.0], [-0.018, -0.018, 0.0]])


def part_points(x: float, y: float, yaw: float) -> np.ndarray:
    pose = homogeneous(rot_z(yaw), np.array([x, y, 0.0]))
    return CORNERS @ pose[:3, :3].T + pose[:3, 3]


def under_the_rig() -> tuple[float, float]:
    centre = (KIN.forward(Q) @ RIG.flange_to_rig)[:2, 3]
    return float(centre[0]), float(centre[1])


def test_the_part_pose_is_measured_from_its_features_and_the_camera_pose():
    x, y = under_the_rig()
    features = ideal_features(part_points(x + 0.004, y - 0.003, 0.35), KIN, RIG, Q)
    part = observe_part(1.0, features, KIN.forward(Q) @ RIG.flange_to_left, RIG.camera)
    np.testing.assert_allclose(part.pose, [x + 0.004, y - 0.003, 0.0, 0.35], atol=1e-9)
    np.testing.assert_array_equal(part.velocity, [0.0, 0.0])
    features.valid[2] = False
    assert observe_part(1.0, features, KIN.forward(Q) @ RIG.flange_to_left, RIG.camera) is None


def test_the_part_velocity_matches_the_image_motion_of_its_features():
    x, y = under_the_rig()
    velocity, dt = np.array([0.02, -0.012]), 1e-4
    before = ideal_features(part_points(x, y, 0.2), KIN, RIG, Q)
    after = ideal_features(part_points(x + velocity[0] * dt, y + velocity[1] * dt, 0.2), KIN, RIG, Q)
    image_velocity = (after.left - before.left) / dt
    measured = part_velocity(before, image_velocity, RIG.camera, KIN.forward(Q) @ RIG.flange_to_left)
    np.testing.assert_allclose(measured, velocity, rtol=1e-3)


@pytest.mark.parametrize("blend", [0.0, 0.1])
def test_the_goal_moves_with_the_part_and_a_measured_yaw_only_nudges_the_estimate(blend):
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.array([0.01, 0.0]))
    approach = GraspApproach(KIN, Q, part, np.array([0.0, 0.06, 0.05]), GraspSettings(yaw_blend=blend))
    np.testing.assert_allclose(approach.goal(2.0)[:3, 3] - approach.goal(0.0)[:3, 3], [0.02, 0.0, 0.0], atol=1e-12)
    goal_yaw = np.arctan2(approach.goal(0.0)[1, 0], approach.goal(0.0)[0, 0])
    flange_yaw = np.arctan2(KIN.forward(Q)[1, 0], KIN.forward(Q)[0, 0])
    assert goal_yaw == pytest.approx(flange_yaw), "the converged flange's yaw, whatever the part's measured yaw"
    approach.observe(PartObservation(0.1, np.array([0.251, 0.2, 0.0, 0.2]), np.array([0.01, 0.0])))
    assert approach.part.pose[3] == pytest.approx(0.1 + blend * 0.1)
    assert approach.part.pose[0] == pytest.approx(0.251)


def test_a_part_at_rest_keeps_the_converged_goal_whatever_is_measured_or_estimated_later():
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.array([0.001, -0.001]))
    offset = np.array([0.0, 0.06, 0.05])
    converged = KIN.forward(Q) @ homogeneous(np.eye(3), offset)
    approach = GraspApproach(KIN, Q, part, offset, at_rest=True)
    approach.observe(PartObservation(0.1, np.array([0.2505, 0.2, 0.0, 0.1]), np.array([0.001, 0.0])))
    np.testing.assert_allclose(approach.goal(0.5), converged, atol=1e-12)
    moving = GraspApproach(KIN, Q, part, offset)
    moving.observe(PartObservation(0.1, np.array([0.2505, 0.2, 0.0, 0.1]), np.array([0.001, 0.0])))
    np.testing.assert_allclose(moving.goal(0.5)[:3, 3] - converged[:3, 3], [0.0009, 0.0, 0.0], atol=1e-12)


def test_the_quill_waits_until_the_tool_is_over_the_part_and_never_outruns_its_brakes():
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2))
    approach = GraspApproach(KIN, Q, part, np.array([0.0, 0.06, 0.08]))
    step = approach.step(0.0, Q)
    assert step.velocity[2] == 0.0 and step.position_error == pytest.approx(0.06, abs=1e-6)
    goal = approach.goal(0.0)
    q_over = KIN.inverse(goal[:3, 3] + np.array([0.0, 0.0, 0.08]), float(np.arctan2(goal[1, 0], goal[0, 0])))
    q_over[3] = Q[3] + (q_over[3] - Q[3] + np.pi) % (2 * np.pi) - np.pi
    near = approach.step(0.0, q_over)
    assert near.velocity[2] == pytest.approx(KIN.velocity_limits[2])
    q_close = q_over.copy()
    q_close[2] += 0.08 - 0.004
    braking = approach.step(0.0, q_close).velocity[2]
    assert 0.0 < braking <= np.sqrt(2.0 * KIN.acceleration_limits[2] * 0.004) + 1e-12


def test_with_a_blind_height_the_quill_waits_above_it_until_the_tool_is_over_the_part():
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2))
    approach = GraspApproach(KIN, Q, part, np.array([0.0, 0.06, 0.12]), GraspSettings(blind_height=0.075))
    goal = approach.goal(0.0)
    yaw = float(np.arctan2(goal[1, 0], goal[0, 0]))

    def quill_speed(offset: float, height: float) -> float:
        q = KIN.inverse(goal[:3, 3] + np.array([offset, 0.0, height]), yaw)
        q[3] = Q[3] + (q[3] - Q[3] + np.pi) % (2 * np.pi) - np.pi
        return approach.step(0.0, q).velocity[2]

    assert quill_speed(0.002, 0.10) > 0.0, "above the blind height it descends while the tool closes in"
    assert quill_speed(0.002, 0.075) == pytest.approx(0.0, abs=1e-9), "not below it, 2 mm from over the part"
    assert quill_speed(0.0002, 0.075) > 0.1, "over the part: the blind plunge"


@pytest.mark.parametrize("speed, reached", [(0.0, False), (0.02, True)])
def test_a_part_at_rest_is_gripped_within_the_tolerance_a_moving_one_within_its_travel_in_a_frame(speed, reached):
    """0.5 mm off over a part at rest is not yet over it (0.3 mm); over one at 2 cm/s it is (0.3 mm plus
    the 0.67 mm the part moves in a 30 Hz frame)."""
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.array([speed, 0.0]))
    approach = GraspApproach(KIN, Q, part, np.array([0.0, 0.06, 0.05]))
    goal = approach.goal(0.0)
    q = KIN.inverse(goal[:3, 3] + np.array([0.0, 0.0005, 0.0]), float(np.arctan2(goal[1, 0], goal[0, 0])))
    q[3] = Q[3] + (q[3] - Q[3] + np.pi) % (2 * np.pi) - np.pi
    step = approach.step(0.0, q, period=1.0 / 30.0)
    assert step.position_error == pytest.approx(0.0005, abs=1e-9) and step.reached is reached


FAST_QUILL = ScaraKinematics(velocity_limits=np.array([1.5, 2.0, 1.0, 3.0]),
                             acceleration_limits=np.array([6.0, 8.0, 10.0, 12.0]))


def approach_heights(kinematics: ScaraKinematics, settings: GraspSettings, period: float,
                     delay_frames: int = 0) -> np.ndarray:
    """(time, height above the grasp, distance from over the part, reached, how far the flange is past the goal
    along the first planar error) every 240 Hz step of a static part's approach from the servo pose, as the task
    runs it: each command shaped within the acceleration limits from the last, acting ``delay_frames`` frames
    later, held for ``period``, followed at those limits; and on for 0.3 s after the grasp pose is reached (the
    task follows the part while it grips)."""
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2))
    approach = GraspApproach(kinematics, Q, part, np.array([0.0, 0.06, 0.12]), settings)
    limits = JointLimits.from_kinematics(kinematics)
    q, velocity, command, rows, dt = Q.copy(), np.zeros(4), np.zeros(4), [], 1.0 / 240.0
    goal = approach.goal(0.0)[:2, 3]
    first_error = goal - kinematics.forward(Q)[:2, 3]
    direction = first_error / np.linalg.norm(first_error)
    commands = [np.zeros(4)] * (delay_frames + 1)
    reached_at = None
    for k in range(int(2.0 / dt)):
        t = k * dt
        if k % round(period / dt) == 0:
            step = approach.step(t, q, period=period, previous=command)
            command, _ = limits.limit_acceleration(step.velocity, command, period)
            commands = [*commands[1:], command]
            if step.reached and reached_at is None:
                reached_at = t
        flange = kinematics.forward(q)
        rows.append((t, flange[2, 3] - approach.goal(t)[2, 3], step.position_error, reached_at is not None,
                     float((flange[:2, 3] - goal) @ direction)))
        if reached_at is not None and t > reached_at + 0.3:
            break
        velocity += np.clip(commands[0] - velocity, -kinematics.acceleration_limits * dt,
                            kinematics.acceleration_limits * dt)
        q = q + velocity * dt
    return np.array(rows)


@pytest.mark.parametrize("gain", [3.0, 6.0, 12.0])
def test_the_closing_speed_is_proportional_near_the_goal_and_never_asks_more_deceleration_than_its_share(gain):
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2))
    approach = GraspApproach(KIN, Q, part, np.array([0.0, 0.06, 0.05]))
    direction = np.array([0.6, 0.8])
    joint_rates = np.abs(KIN.planar_joint_velocities(Q, np.array([*direction, 0.0])))
    moving = joint_rates > 0.0
    share = approach.settings.braking * np.min(KIN.acceleration_limits[moving] / joint_rates[moving])
    distances = np.linspace(1e-5, 0.1, 2001)
    speeds = np.array([approach.closing_speed(Q, d * direction, gain) for d in distances])
    knee = share / gain ** 2
    np.testing.assert_allclose(speeds[distances <= knee], gain * distances[distances <= knee], rtol=1e-12)
    assert (speeds <= gain * distances * (1 + 1e-12)).all()
    deceleration = np.diff(speeds ** 2) / (2.0 * np.diff(distances))
    assert deceleration.max() <= share * (1 + 1e-3), "braking into the proportional law at most at its share"
    assert deceleration.max() >= share * 0.99, "and using it"


@pytest.mark.parametrize("kinematics", [KIN, FAST_QUILL], ids=["lab arm", "fast arm"])
@pytest.mark.parametrize("delay_frames", [0, 1])
def test_the_tool_closes_on_the_part_without_passing_it_though_commands_act_a_frame_late(kinematics, delay_frames):
    """The 6 cm from the servo pose to over the part: the closing speed brakes within the acceleration limits
    (the proportional law alone passed the goal by 1.4 mm with a frame of delay)."""
    rows = approach_heights(kinematics, GraspSettings(), 1.0 / 30.0, delay_frames)
    assert rows[-1, 3], "reached the grasp pose"
    assert rows[:, 4].max() < 2e-4, f"went {rows[:, 4].max() * 1000:.2f} mm past the goal"


@pytest.mark.parametrize("kinematics, settings", [
    (KIN, GraspSettings()), (FAST_QUILL, GraspSettings(descent_gain=12.0)), (FAST_QUILL, GraspSettings()),
    (FAST_QUILL, GraspSettings(blind_height=0.075)), (FAST_QUILL, GraspSettings(gain=10.0)),
    (KIN, GraspSettings(gain=15.0))],
    ids=["lab quill", "fast quill, low gain", "fast quill", "fast quill, blind hold", "fast quill, brisker arm",
         "lab quill, brisker arm"])
def test_a_quill_whose_command_holds_a_frame_stops_before_the_part(kinematics, settings):
    """The grasp height is 3 mm above the part (the simulator's contact gap): the quill may not go past it by
    half of that, though each command holds for a frame, before or after it is reached. Before the frame-held
    cap the 1 m/s quill went 13 mm past at the default gains and the lab quill 4 mm after reaching it. The
    task scales the quill's change with the arm's, so an arm that asked for more deceleration than it has cut
    the quill's braking: before the closing speed the fast quill went 24 mm past at ``gain`` 10, the lab quill
    8 mm at 15."""
    rows = approach_heights(kinematics, settings, 1.0 / 30.0)
    assert rows[-1, 3], "reached the grasp pose"
    assert rows[:, 1].min() > -0.0015, f"went {-rows[:, 1].min() * 1000:.1f} mm past the grasp height"


@pytest.mark.parametrize("current", [0.0, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("distance", [0.001, 0.01, 0.05, 0.2])
def test_the_frame_held_speed_stops_within_its_distance(current, distance):
    """Integrated at 10 kHz: reach the command at the acceleration limit, hold it the frame, brake."""
    acceleration, period, limit = 10.0, 1.0 / 30.0, 1.0
    speed = frame_held_speed(distance, current, limit, acceleration, period)
    assert max(0.0, current - acceleration * period) - 1e-12 <= speed <= min(limit, current + acceleration * period)
    v, travelled, dt = current, 0.0, 1e-4
    for k in range(int(2.0 / dt)):
        target = speed if k * dt < period else 0.0
        v += float(np.clip(target - v, -acceleration * dt, acceleration * dt))
        travelled += v * dt
    assert travelled == pytest.approx(frame_held_stop_distance(speed, current, acceleration, period), abs=2e-4)
    full_braking = current ** 2 / (2.0 * acceleration)
    if speed < min(limit, current + acceleration * period) and full_braking < distance:
        assert travelled == pytest.approx(distance, abs=2e-4), "the largest such speed"
    if full_braking >= distance:
        assert speed == pytest.approx(max(0.0, current - acceleration * period)), "full braking"
