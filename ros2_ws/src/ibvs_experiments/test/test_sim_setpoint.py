"""The shipped scenarios are servoable: the servo pose stays in reach and away from the arm's singularity."""
import numpy as np
import pytest

from ibvs_common.paths import package_share
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import rot_z
from scara_driver_sim.scenario import PartTrajectory, load_scenario

SCENARIOS = package_share("scara_driver_sim") / "config" / "scenarios"


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.yaml")))
def test_every_shipped_scenario_keeps_the_servo_pose_clear_of_the_stretched_arm(name):
    """Over 40 s of the part's path the servo pose stays reachable, the elbow at least 25 deg from straight."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    trajectory = PartTrajectory(scenario)
    kinematics = ScaraKinematics()
    offset = StereoRig().flange_to_rig[:3, 3]
    for t in np.arange(0.0, 40.0, 0.1):
        x, y, yaw = trajectory.pose(t)
        flange = np.array([x, y, 0.2]) - rot_z(yaw) @ np.diag([1.0, -1.0, -1.0]) @ offset
        q = kinematics.inverse(flange, yaw, elbow_up=True)
        assert abs(q[1]) > np.radians(25.0), f"{name} at t = {t:.1f} s: elbow {np.degrees(q[1]):.1f} deg"


@pytest.mark.parametrize("verge_deg", [0.0, 5.0])
def test_ground_truth_view_projects_the_simulated_part_where_the_simulated_cameras_see_it(verge_deg):
    """The runner's ground-truth pixels (kinematics, rig, part model, rectification) agree with the simulator's
    own camera poses and part, for a parallel and a verged rig, at joints away from the set-point; its rectified
    left camera on the flange (the runner's camera twist) sees them there through the rectified intrinsics."""
    import dataclasses

    from ibvs_experiments.sim_setpoint import GroundTruthView, scenario_calibration
    from scara_driver_sim.scenario import CameraSpec, Scenario
    from scara_driver_sim.world import SimWorld
    from stereo_camera.rectification import StereoRectifier

    scenario = dataclasses.replace(Scenario(name="probe", part="aruco", part_start=(0.25, 0.21, 0.3)),
                                   camera=CameraSpec(verge_angle=float(np.radians(verge_deg))))
    view = GroundTruthView(scenario)
    calibration, extrinsics = scenario_calibration(scenario)
    rectifier = StereoRectifier(calibration, calibration, extrinsics)
    world = SimWorld(scenario, renderer="tiny")
    try:
        pose = world.part_pose()
        table_pose = (pose[0, 3], pose[1, 3], float(np.arctan2(pose[1, 0], pose[0, 0])))
        for q in ([0.3, 1.2, 0.05, 0.4], [0.1, 1.6, 0.02, -0.2]):
            world._put_joints(q)
            expected = []
            for side, camera_pose in zip(("left", "right"), world.camera_poses()):
                world_to_camera = np.linalg.inv(camera_pose)
                points = world.part_feature_points() @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
                expected.append(rectifier.rectify_points(side, world.camera.project(points)))
            np.testing.assert_allclose(view.part_pixels(np.array(q), table_pose), np.hstack(expected), atol=1e-4)
            to_rectified = np.linalg.inv(view.kinematics.forward(np.array(q)) @ view.flange_to_rectified_left)
            in_rectified = world.part_feature_points() @ to_rectified[:3, :3].T + to_rectified[:3, 3]
            projected = in_rectified @ rectifier.left_projection[:, :3].T
            np.testing.assert_allclose(projected[:, :2] / projected[:, 2:], expected[0], atol=1e-4)
    finally:
        world.close()
