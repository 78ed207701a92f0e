"""The PyBullet world: kinematics match the model, images obey the pinhole model, grasping, determinism."""
import dataclasses
import sys

import cv2
import numpy as np
import pytest

from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import invert_transform
from scara_description.urdf import TOOL_LENGTH
from scara_driver_sim.scenario import CameraSpec, PathSpec, Scenario
from scara_driver_sim.world import (
    CENTRE_HOLE_RADIUS,
    HOLE_RADII,
    TABLE_CENTRE,
    TABLE_HALF_EXTENTS,
    SimWorld,
    egl_available,
    part_features,
)

RENDERERS = ["tiny"] + (["egl"] if egl_available() else [])
ROUND = Scenario(name="round", part="round_part", part_start=(0.268, 0.223, 0.4))


@pytest.fixture(scope="module", params=RENDERERS)
def round_world(request):
    world = SimWorld(ROUND, renderer=request.param)
    yield world
    world.close()


def project(world, points, pose, distortion=None):
    in_camera = points @ invert_transform(pose)[:3, :3].T + invert_transform(pose)[:3, 3]
    if distortion is None:
        return world.camera.project(in_camera)
    projected, _ = cv2.projectPoints(in_camera, np.zeros(3), np.zeros(3), world.camera.matrix, np.array(distortion))
    return projected.reshape(-1, 2)


def dark_blob_centroids(image, seeds):
    """Centroid of darkness (255 - grey) in a window around each expected point."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(float)
    darkness = np.clip(90.0 - grey, 0.0, None)
    centroids = []
    for u, v in seeds:
        u0, v0 = int(round(u)), int(round(v))
        window = darkness[v0 - 14:v0 + 15, u0 - 14:u0 + 15]
        vs, us = np.mgrid[v0 - 14:v0 + 15, u0 - 14:u0 + 15]
        centroids.append([(window * us).sum() / window.sum(), (window * vs).sum() / window.sum()])
    return np.array(centroids)


def test_flange_link_matches_the_kinematic_model(round_world):
    for q in ([0.2, 1.5, 0.05, 0.3], [-1.0, -0.5, 0.12, 4.0], [2.0, 2.2, 0.0, -5.5]):
        q = np.array(q)
        for index, value in zip(round_world.joint_indices, q):
            round_world._call("resetJointState", round_world.robot_id, index, value, 0.0)
        np.testing.assert_allclose(round_world.link_pose(round_world.flange_link),
                                   round_world.kinematics.forward(q), atol=1e-7)
    round_world.reset()


def place_part_at_pixel(world, pixel):
    """Move the part so that its centre hole is seen at ``pixel`` of the left image (on the table plane)."""
    pose = world.camera_poses()[0]
    ray = pose[:3, :3] @ np.linalg.solve(world.camera.matrix, np.array([pixel[0], pixel[1], 1.0]))
    top = part_features("round_part").points[0, 2]
    origin = pose[:3, 3] + (top - pose[2, 3]) / ray[2] * ray
    _, orientation = world._call("getBasePositionAndOrientation", world.part_id)
    world._call("resetBasePositionAndOrientation", world.part_id,
                (origin[0], origin[1], world._part_centre_height), orientation)


@pytest.mark.parametrize("pixel", [None, (280.0, 80.0), (560.0, 400.0)])
def test_rendered_images_obey_the_pinhole_model(round_world, pixel):
    """Hole centroids at their projections within 0.15 px in both images, in the middle of the view and near
    its corners (a wrong scale of the pixel grid shows there)."""
    if pixel is not None:
        place_part_at_pixel(round_world, pixel)
    left, right = round_world.render()
    points = round_world.part_feature_points()
    for image, pose in zip((left, right), round_world.camera_poses()):
        expected = project(round_world, points, pose)
        found = dark_blob_centroids(image, expected)
        assert np.abs(found - expected).max() < 0.15, (round_world.renderer, found - expected)
    round_world.reset()


def test_rendered_holes_have_the_modelled_size(round_world):
    """Each hole's dark area, as a radius in mm at its depth, within 0.1 mm of the model's (PyBullet's own
    cylinders render ~0.8 mm wider)."""
    left, _ = round_world.render()
    pose = round_world.camera_poses()[0]
    in_camera = round_world.part_feature_points() @ invert_transform(pose)[:3, :3].T + invert_transform(pose)[:3, 3]
    grey = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    radii = (CENTRE_HOLE_RADIUS,) + HOLE_RADII
    for (u, v), depth, radius in zip(round_world.camera.project(in_camera), in_camera[:, 2], radii):
        window = grey[int(v) - 20:int(v) + 21, int(u) - 20:int(u) + 21]
        rendered = np.sqrt((window < 100).sum() / np.pi) * depth / round_world.camera.fx
        assert abs(rendered - radius) < 1e-4, (round_world.renderer, rendered, radius)


def test_supersampled_pixels_integrate_over_their_area_and_keep_the_pinhole_model():
    """With ``camera.supersampling`` 2 a pixel is the mean of 2 x 2 samples (grey levels between the part's and
    a hole's appear along the holes' rims) and the holes stay at their projections."""
    small = CameraSpec(width=320, height=240, fx=311.0, fy=311.0, cx=160.0, cy=120.5)
    images = {}
    for factor in (1, 2):
        world = SimWorld(dataclasses.replace(ROUND, camera=dataclasses.replace(small, supersampling=factor)),
                         renderer="tiny")
        try:
            left, _ = world.render()
            expected = project(world, world.part_feature_points(), world.camera_poses()[0])
            assert left.shape == (240, 320, 3)
            assert np.abs(dark_blob_centroids(left, expected) - expected).max() < 0.15
            grey = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY).astype(int)
            images[factor] = sum(int(((window > 40) & (window < 150)).sum()) for window in
                                 (grey[int(v) - 6:int(v) + 7, int(u) - 6:int(u) + 7] for u, v in expected))
        finally:
            world.close()
    assert images[2] > 2 * images[1], images


def test_lens_distortion_follows_the_plumb_bob_model():
    c920 = (0.12, -0.26, 0.0, 0.0, 0.10)
    scenario = dataclasses.replace(ROUND, camera=CameraSpec(distortion=c920),
                                   part_start=(0.29, 0.27, 0.4))
    world = SimWorld(scenario, renderer="tiny")
    try:
        left, _ = world.render()
        pose = world.camera_poses()[0]
        points = world.part_feature_points()
        distorted = project(world, points, pose, c920)
        assert np.linalg.norm(distorted - project(world, points, pose), axis=1).max() > 1.0
        assert np.abs(dark_blob_centroids(left, distorted) - distorted).max() < 0.35
    finally:
        world.close()


def test_marker_part_is_detected_at_its_projected_corners():
    world = SimWorld(dataclasses.replace(ROUND, part="aruco"), renderer="tiny")
    try:
        left, _ = world.render()
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), parameters)
        corners, ids, _ = detector.detectMarkers(cv2.cvtColor(left, cv2.COLOR_RGB2GRAY))
        assert ids is not None and ids.ravel().tolist() == [0]
        expected = project(world, world.part_feature_points(), world.camera_poses()[0])
        # the marker is drawn where it should be, in ArUco corner order; sub-pixel accuracy of the
        # renderer itself is checked on disc centroids above (ArUco's corner refinement is ~1 px here)
        assert np.abs(corners[0].reshape(4, 2) - expected).max() < 1.5
    finally:
        world.close()


def test_joints_follow_velocity_commands():
    world = SimWorld(ROUND, renderer="tiny")
    try:
        q0, _ = world.joint_state()
        command = np.array([0.1, -0.2, 0.02, 0.5])
        for _ in range(240):
            world.step(command)
        q1, qd = world.joint_state()
        np.testing.assert_allclose(q1 - q0, command, rtol=0.01, atol=2e-4)
        np.testing.assert_allclose(qd, command, rtol=0.01, atol=1e-4)
    finally:
        world.close()


def test_the_twin_puts_the_robot_at_the_joints_and_the_part_on_its_path_once_a_frame():
    sliding = dataclasses.replace(ROUND, path=PathSpec(type="conveyor", speed=0.03, direction=0.0, length=0.5))
    world = SimWorld(sliding, renderer="tiny")
    try:
        q = np.array([0.3, 1.2, 0.01, -0.4])
        x0 = world.part_pose()[0, 3]
        for _ in range(30):
            world.follow(q, 1.0 / 30.0)
        np.testing.assert_allclose(world.joint_state()[0], q, atol=1e-9)
        assert world.time == pytest.approx(1.0)
        assert world.part_pose()[0, 3] - x0 == pytest.approx(0.03 * 29.0 / 30.0, abs=1e-6), "placed at the frame's time"
    finally:
        world.close()


def test_suction_grasps_the_part_only_within_reach_and_lifts_it():
    x, y, _ = ROUND.part_start
    top = part_features("round_part").points[0, 2]
    kinematics = SimWorld.__init__.__globals__["ScaraKinematics"]()
    q_grasp = kinematics.inverse(np.array([x, y, top + TOOL_LENGTH + 0.003]), 0.0)
    world = SimWorld(dataclasses.replace(ROUND, robot_start=tuple(q_grasp)), renderer="tiny")
    try:
        assert world.set_suction(True)
        for _ in range(240):
            world.step(np.array([0.0, 0.0, -0.05, 0.0]))
        assert world.part_pose()[2, 3] > 0.04
        world.set_suction(False)
        for _ in range(240):
            world.step(np.zeros(4))
        assert world.part_pose()[2, 3] < 0.005
        world.reset()
        assert world.part_pose()[2, 3] < 0.005 and not world.suction_on
    finally:
        world.close()
    far = SimWorld(ROUND, renderer="tiny")
    try:
        assert not far.set_suction(True)
    finally:
        far.close()


@pytest.mark.parametrize("part", ["aruco", "round_part"])
def test_the_painted_table_top_gives_the_image_tinyrenderer_draws(part):
    """Views looking down and tilted (painted), and views past the table's edge (drawn: the test checks that
    the painting is not chosen there), at the start and after the robot has moved."""
    from scipy.spatial.transform import Rotation

    from scara_driver_sim.rendering import opengl_view_matrix

    camera = CameraSpec(width=160, height=120, fx=155.5, fy=155.5, cx=80.0, cy=60.0)
    world = SimWorld(dataclasses.replace(ROUND, part=part, camera=camera), renderer="tiny")
    painted = 0
    try:
        for q in ([0.3, 0.5, 0.0, 0.4], [-0.4, 1.2, 0.05, -1.0], [3.0, 0.0, 0.0, 0.0]):
            world._put_joints(q)
            for tilt in (0.0, 10.0, 40.0, 80.0):
                pose = world.camera_poses()[0].copy()
                pose[:3, :3] = pose[:3, :3] @ Rotation.from_euler("x", tilt, degrees=True).as_matrix()
                view = opengl_view_matrix(pose)
                painted += world._paints_table_top(view)
                np.testing.assert_array_equal(world.render_view(view),
                                              world.render_view(view, table_by_renderer=True), err_msg=f"{q} {tilt}")
        past_edge = np.diag([1.0, -1.0, -1.0, 1.0])  # looking down; the image's 160 px span 0.309 m of the table
        past_edge[:3, 3] = (TABLE_CENTRE[0] - TABLE_HALF_EXTENTS[0] + 0.1543 - 0.01, 0.1, 0.3)  # 1 cm past its edge
        view = opengl_view_matrix(past_edge)
        assert not world._paints_table_top(view)
        np.testing.assert_array_equal(world.render_view(view), world.render_view(view, table_by_renderer=True))
    finally:
        world.close()
    assert 4 <= painted <= 8, painted


def test_a_view_sees_only_the_rectangle_when_its_four_corners_land_inside_it():
    from scara_driver_sim.rendering import sees_only_rectangle

    camera = CameraSpec(width=100, height=80, fx=100.0, fy=100.0, cx=50.0, cy=40.0).rig().camera
    down = np.diag([1.0, -1.0, -1.0, 1.0])  # optical z along -z of the world
    down[:3, 3] = (0.0, 0.0, 1.0)  # 1 m above the plane z = 0: the footprint is 1.0 x 0.8 m
    assert sees_only_rectangle(camera, down, (-0.51, 0.51), (-0.41, 0.41), 0.0)
    assert not sees_only_rectangle(camera, down, (-0.49, 0.51), (-0.41, 0.41), 0.0)
    assert not sees_only_rectangle(camera, down, (-0.51, 0.51), (-0.41, 0.41), 1.0), "the camera at the plane"
    up = down.copy()
    up[:3, :3] = np.eye(3)
    assert not sees_only_rectangle(camera, up, (-9.0, 9.0), (-9.0, 9.0), 0.0), "looking away from the plane"


def test_same_commands_give_bit_identical_runs():
    def run():
        world = SimWorld(dataclasses.replace(ROUND, camera=CameraSpec(width=160, height=120, fx=155.5, fy=155.5,
                                                                      cx=80.0, cy=60.0, noise_std=2.0)),
                         renderer="tiny")
        rng = np.random.default_rng(3)
        try:
            for k in range(120):
                world.step(np.array([0.05 * np.sin(k / 10), 0.1, 0.01, -0.2]))
            return world.joint_state()[0], world.render(rng)[0]
        finally:
            world.close()
    (q_a, image_a), (q_b, image_b) = run(), run()
    np.testing.assert_array_equal(q_a, q_b)
    np.testing.assert_array_equal(image_a, image_b)


def test_the_right_camera_rendered_by_a_second_process_gives_the_same_images_and_the_worker_ends():
    """Distortion and noise too (the worker answers the raw image; the world adds them in one process's order),
    with the robot and the part moving (their poses must follow to the worker)."""
    path = PathSpec(type="circular", speed=0.05, radius=0.02, centre=(0.25, 0.223))
    camera = CameraSpec(width=160, height=120, fx=155.5, fy=155.5, cx=80.0, cy=60.0, noise_std=2.0,
                        distortion=(-0.05, 0.01, 0.0, 0.0, 0.0))
    scenario = dataclasses.replace(ROUND, path=path, camera=camera)
    one, two = SimWorld(scenario, renderer="tiny"), SimWorld(scenario, renderer="tiny", parallel_render=True)
    worker = two._render_worker._process
    try:
        for k in range(12):
            command = np.array([0.2 * np.sin(k / 3), 0.3, 0.02, -0.4])
            for world in (one, two):
                for _ in range(8):
                    world.step(command)
            pairs = [world.render(np.random.default_rng(k)) for world in (one, two)]
            np.testing.assert_array_equal(pairs[0][0], pairs[1][0])
            np.testing.assert_array_equal(pairs[0][1], pairs[1][1])
            assert pairs[1][1].flags.writeable
    finally:
        one.close()
        two.close()
    assert worker.poll() == 0, "the worker process ended with the world"


def test_the_render_worker_leaves_a_sigint_to_its_parent_and_ends_when_the_world_closes():
    import os
    import signal

    world = SimWorld(ROUND, renderer="tiny", parallel_render=True)
    worker = world._render_worker._process
    try:
        assert os.getpgid(worker.pid) != os.getpgid(0), "a SIGINT to the parent's process group passes it by"
        before = world.render()[1]
        worker.send_signal(signal.SIGINT)
        np.testing.assert_array_equal(world.render()[1], before)
        assert worker.poll() is None
    finally:
        world.close()
    assert worker.poll() == 0


def test_a_render_worker_that_never_reports_ready_is_stopped_with_an_error(monkeypatch):
    import time

    from scara_driver_sim import render_worker

    monkeypatch.setattr(render_worker, "WORKER_COMMAND", (sys.executable, "-c", "import time; time.sleep(60)"))
    monkeypatch.setattr(render_worker, "READY_TIMEOUT_S", 0.5)
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="did not report ready within 0.5 s"):
        render_worker.RenderWorker(ROUND, "tiny", ScaraKinematics())
    assert time.monotonic() - started < 10.0
