"""The vision front end on simulator images through the real graph: driver -> stereo_camera -> feature_tracker."""
import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState, PointCloud2

from ibvs_common.feature_cloud import from_cloud
from ibvs_testing import node_process, wait_until
from scara_driver_sim.world import part_features

CAMERA = "camera: {width: 320, height: 240, fx: 311.0, fy: 311.0, cx: 160.0, cy: 120.5, fps: 15.0}\n"
C920_DISTORTION = (0.12, -0.26, 0.0, 0.0, 0.10)


def pose_matrix(msg):
    p, q = msg.pose.position, msg.pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, [p.x, p.y, p.z]
    return transform


@pytest.mark.parametrize("part, input_images, distortion", [
    ("aruco", "rectified", None), ("round_part", "rectified", None), ("aruco", "raw", None),
    ("aruco", "raw", C920_DISTORTION)])
def test_features_match_ground_truth_through_the_graph(ros_env, probe, tmp_path, part, input_images, distortion):
    """Detected on the rectified pair, or on the raw pair with only the points rectified (a lens with the
    distortion of a C920 too: the raw points must be undistorted and rectified right)."""
    scenario = tmp_path / "scenario.yaml"
    camera = CAMERA if distortion is None else CAMERA.replace("}", f", distortion: {list(distortion)}}}")
    scenario.write_text(f"name: vision\npart: {part}\npart_start: [0.268, 0.223, 0.4]\n{camera}")
    clouds, targets, cameras = [], {}, {}
    probe.create_subscription(PointCloud2, "/features/stereo", clouds.append, 10)
    key = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec)
    probe.create_subscription(PoseStamped, "/sim/target_pose", lambda m: targets.__setitem__(key(m), m), 10)
    probe.create_subscription(PoseStamped, "/sim/left_camera_pose", lambda m: cameras.__setitem__(key(m), m), 10)
    with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                      ["-p", f"scenario_file:={scenario}", "-p", "renderer:=tiny"]) as driver, \
            node_process("stereo_camera", "stereo_camera_node", ros_env, []) as camera, \
            node_process("feature_tracker", "feature_tracker_node", ros_env,
                         ["-p", f"target_model:={part}", "-p", f"input_images:={input_images}"]) as tracker:
        assert wait_until(probe, lambda: len(clouds) >= 3 and key(clouds[-1]) in targets and key(clouds[-1])
                          in cameras, 60.0), (driver.lines[-3:], camera.lines[-3:], tracker.lines[-3:])
    cloud = clouds[-1]
    assert cloud.header.frame_id == "left_camera_optical_frame"
    features = from_cloud(cloud)
    assert features.valid.all() and features.ids.tolist() == list(range(len(features.ids)))
    world_to_left = np.linalg.inv(pose_matrix(cameras[key(cloud)]))
    part_pose = pose_matrix(targets[key(cloud)])
    truth = (world_to_left @ part_pose @ np.c_[part_features(part).points, np.ones(len(features.ids))].T)[:3].T
    np.testing.assert_allclose(features.points, truth, atol=3e-3)


def test_a_resent_pair_gets_the_same_features_again(ros_env, probe, tmp_path):
    """A lockstep driver held at frame 0 resends it every 0.25 s; the tracker answers each resend with the cloud
    of the first search (a second search, in the window the first one set, could differ in the last digits)."""
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(f"name: held\npart: aruco\npart_start: [0.268, 0.223, 0.4]\n{CAMERA}")
    clouds = []
    probe.create_subscription(PointCloud2, "/features/stereo", clouds.append, 10)
    probe.create_publisher(JointState, "/scara/joint_velocity_cmd", 10)
    with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                      ["-p", f"scenario_file:={scenario}", "-p", "renderer:=tiny", "-p", "time_mode:=lockstep",
                       "-p", "hold_until_started:=true"]) as driver, \
            node_process("stereo_camera", "stereo_camera_node", ros_env, []) as camera, \
            node_process("feature_tracker", "feature_tracker_node", ros_env, []) as tracker:
        assert wait_until(probe, lambda: len(clouds) >= 3, 60.0), (driver.lines[-3:], camera.lines[-3:],
                                                                   tracker.lines[-3:])
    assert {(c.header.stamp.sec, c.header.stamp.nanosec) for c in clouds} == {(0, 0)}
    assert from_cloud(clouds[0]).valid.all()
    assert all(c == clouds[0] for c in clouds[1:])
