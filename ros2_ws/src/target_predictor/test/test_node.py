"""target_predictor as a ROS process: a part moving on the table seen by a still camera, estimator switched live."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, JointState, PointCloud2

from ibvs_common.feature_cloud import from_prediction_cloud, to_cloud
from ibvs_common.graph import call_service
from ibvs_core.features import StereoFeatures
from ibvs_testing import node_process, wait_until
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig

FX, CX, CY, BASELINE = 622.0, 320.0, 241.0, 0.06
Q = np.array([0.6, 1.0, 0.02, 0.0])
PERIOD = 1.0 / 30.0
VELOCITY = np.array([0.02, -0.01])


def camera_infos():
    infos = []
    for tx in (0.0, -FX * BASELINE):
        info = CameraInfo(width=640, height=480)
        info.p = [FX, 0.0, CX, tx, 0.0, FX, CY, 0.0, 0.0, 0.0, 1.0, 0.0]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        infos.append(info)
    return infos


def features_at(t, camera_pose):
    """Four corners of a part moving at VELOCITY under the camera, seen in both rectified images."""
    centre = camera_pose[:2, 3] + VELOCITY * t
    corners = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]]) + centre
    base_points = np.column_stack([corners, np.full(4, 0.004)])
    inverse = np.linalg.inv(camera_pose)
    points = base_points @ inverse[:3, :3].T + inverse[:3, 3]
    left = np.column_stack([FX * points[:, 0] / points[:, 2] + CX, FX * points[:, 1] / points[:, 2] + CY])
    right = np.column_stack([FX * (points[:, 0] - BASELINE) / points[:, 2] + CX, left[:, 1]])
    return StereoFeatures(np.arange(4), np.ones(4, bool), left, right, points)


def set_parameter(probe, name, value):
    request = SetParameters.Request(parameters=[Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))])
    response = call_service(probe, probe.create_client(SetParameters, "/target_predictor/set_parameters"), request,
                            30.0)
    assert response is not None
    return response.results[0]


def test_predictor_publishes_target_velocity_and_switches_estimator_live(ros_env, probe):
    kinematics = ScaraKinematics()
    camera_pose = kinematics.forward(Q) @ StereoRig().flange_to_left
    predictions, diagnostics = [], []
    probe.create_subscription(PointCloud2, "/target/prediction", predictions.append, 10)
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    info_pubs = [probe.create_publisher(CameraInfo, f"/stereo/{side}/camera_info_rect", qos_profile_sensor_data)
                 for side in ("left", "right")]
    joints_pub = probe.create_publisher(JointState, "/joint_states", 10)
    features_pub = probe.create_publisher(PointCloud2, "/features/stereo", 10)
    with node_process("target_predictor", "target_predictor_node", ros_env,
                      ["-p", "estimator:=kf", "-p", "lookahead_s:=0.0"]) as process:
        assert wait_until(probe, lambda: features_pub.get_subscription_count() and joints_pub.get_subscription_count()
                          and probe.count_publishers("/target/prediction"), 30.0), \
            process.lines

        def send(k):
            stamp_ns = 1_000_000_000 + int(k * PERIOD * 1e9)
            for pub, info in zip(info_pubs, camera_infos()):
                pub.publish(info)
            joints = JointState(name=list(kinematics.joint_names), position=Q.tolist(), velocity=[0.0] * 4)
            joints.header.stamp.sec, joints.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
            joints_pub.publish(joints)
            cloud = to_cloud(features_at(k * PERIOD, camera_pose), joints.header)
            count = len(predictions)
            features_pub.publish(cloud)
            assert wait_until(probe, lambda: len(predictions) > count, 10.0), process.lines
            return joints.header.stamp

        for k in range(60):
            stamp = send(k)
        last = predictions[-1]
        assert (last.header.stamp.sec, last.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
        prediction = from_prediction_cloud(last)
        assert prediction.tracked.all()
        step = 1e-3
        expected = (features_at(59 * PERIOD + step, camera_pose).left - features_at(59 * PERIOD - step, camera_pose).left) \
            / (2 * step)
        np.testing.assert_allclose(prediction.velocity_left, expected, atol=0.15 * np.abs(expected).max())
        assert np.isfinite(prediction.sigma).all() and (prediction.sigma < 0.005).all()

        assert set_parameter(probe, "estimator", "rls").successful
        assert not set_parameter(probe, "estimator", "particle").successful
        for k in range(60, 70):
            send(k)

        def reports_rls():
            return any(s.name.startswith("target_predictor") and {kv.key: kv.value for kv in s.values}.get(
                "estimator") == "rls" and int({kv.key: kv.value for kv in s.values}["resets"]) >= 4
                for d in diagnostics for s in d.status)
        assert wait_until(probe, reports_rls, 10.0), process.lines
        assert from_prediction_cloud(predictions[-1]).tracked.all()
    assert process.poll() == 0
