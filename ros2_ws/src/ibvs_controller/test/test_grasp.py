"""The part's pose and velocity from its stereo features, and the approach that follows a moving part."""
import numpy as np
import pytest

from ibvs_controller.grasp import GraspApproach, GraspSettings, PartObservation, observe_part, part_velocity
from ibvs_controller.kinematic_loop import ideal_features
from scara_description.kinematics import ScaraKinematics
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


FAST_QUILL = ScaraKinematics(velocity_limits=np.array([1.5, 2.0, 1.0, 3.0]),
                             acceleration_limits=np.array([6.0, 8.0, 10.0, 12.0]))


def approach_heights(kinematics: ScaraKinematics, settings: GraspSettings, period: float) -> np.ndarray:
    """(time, height above the grasp, distance from over the part) of a static part's approach from the servo
    pose, each command held for ``period`` and followed within the acceleration limits (240 Hz)."""
    part = PartObservation(0.0, np.array([0.25, 0.2, 0.0, 0.1]), np.zeros(2))
    approach = GraspApproach(kinematics, Q, part, np.array([0.0, 0.06, 0.12]), settings)
    q, velocity, command, rows, dt = Q.copy(), np.zeros(4), np.zeros(4), [], 1.0 / 240.0
    for k in range(int(1.5 / dt)):
        t = k * dt
        if k % round(period / dt) == 0:
            step = approach.step(t, q)
            rows.append((t, kinematics.forward(q)[2, 3] - approach.goal(t)[2, 3], step.position_error))
            if step.reached:
                break
            command = step.velocity
        velocity += np.clip(command - velocity, -kinematics.acceleration_limits * dt,
                            kinematics.acceleration_limits * dt)
        q = q + velocity * dt
    return np.array(rows)


@pytest.mark.parametrize("kinematics, descent_gain", [(KIN, 25.0), (FAST_QUILL, 12.0)], ids=["lab quill", "fast quill"])
def test_a_quill_whose_command_holds_a_frame_stops_before_the_part(kinematics, descent_gain):
    """The grasp height is 3 mm above the part (the simulator's contact gap): the quill may not go past it by
    half of that, though each command holds for a frame, at the descent gains the docs give (with 25 1/s the
    1 m/s quill went 19 mm past)."""
    rows = approach_heights(kinematics, GraspSettings(descent_gain=descent_gain), 1.0 / 30.0)
    assert rows[-1, 1] < 0.002, "reached the grasp height"
    assert rows[:, 1].min() > -0.0015, f"went {-rows[:, 1].min() * 1000:.1f} mm past the grasp height"

