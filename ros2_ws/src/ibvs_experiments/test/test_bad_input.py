"""Bad input everywhere: parameters, files and messages get a clear error naming the item, and never motion."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2, PointField
from std_msgs.msg import Header

from ibvs_common.feature_cloud import to_cloud
from ibvs_core.features import StereoFeatures
from ibvs_testing import node_process, wait_until

BAD_START = [
    ("ibvs_controller", "ibvs_controller_node", ["-p", "gain:=100.0"], "gain"),
    ("ibvs_controller", "ibvs_controller_node", ["-p", "gain:=fast"], "gain"),
    ("ibvs_controller", "ibvs_controller_node", ["-p", "mode:=trinocular"], "mode"),
    ("target_predictor", "target_predictor_node", ["-p", "estimator:=particle"], "estimator"),
    ("target_predictor", "target_predictor_node", ["-p", "forgetting:=1.5"], "forgetting"),
    ("feature_tracker", "feature_tracker_node", ["-p", "row_tolerance:=-1.0"], "row_tolerance"),
    ("stereo_camera", "stereo_camera_node", ["-p", "rate:=0.0"], "rate"),
    ("scara_driver_sim", "scara_driver_node", ["-p", "watchdog_timeout:=99.0"], "watchdog_timeout"),
    ("scara_driver_sim", "scara_driver_node", ["-p", "scenario_file:=/nonexistent/scenario.yaml"],
     "/nonexistent/scenario.yaml"),
    ("scara_driver_sim", "scara_driver_node", ["-p", "backend:=usb"], "backend"),
]


@pytest.mark.parametrize("package, executable, arguments, named", BAD_START,
                         ids=[f"{case[1]}-{case[3]}" for case in BAD_START])
def test_a_bad_parameter_stops_start_up_with_one_line_naming_it(ros_env, package, executable, arguments, named):
    with node_process(package, executable, ros_env, arguments) as process:
        assert process.wait(60.0) == 2, process.lines
    output = "\n".join(process.lines)
    assert "start-up failed" in output and named in output and "Traceback" not in output, output


@pytest.mark.parametrize("text", ["features: [1, 2", "features: []", "features: [{u_l: 1.0}]", "- just a list"])
def test_a_malformed_setpoint_file_stops_the_controller_naming_the_file(ros_env, tmp_path, text):
    path = tmp_path / "setpoint.yaml"
    path.write_text(text)
    with node_process("ibvs_controller", "ibvs_controller_node", ros_env, ["-p", f"setpoint_file:={path}"]) as process:
        assert process.wait(60.0) == 2, process.lines
    assert str(path) in "\n".join(process.lines)


def bad_clouds():
    good = StereoFeatures.empty(4)
    good.valid[:] = True
    good.left[:] = good.right[:] = 100.0
    good.points[:] = [0.0, 0.0, 0.2]
    nan = to_cloud(good, Header())
    records = bytearray(nan.data)
    records[8:12] = np.float32(np.nan).tobytes()
    nan.data = bytes(records)
    foreign = to_cloud(good, Header())
    foreign.fields = [PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1)]
    short = to_cloud(good, Header())
    short.data = short.data[:-5]
    future = to_cloud(good, Header())
    future.header.stamp.sec = 2_000_000_000
    for k, cloud in enumerate((nan, foreign, short)):
        cloud.header.stamp.sec = k + 1  # one frame each: a frame seen again would just get its answer again
    return [nan, foreign, short, future]


def test_the_controller_answers_garbage_features_with_zero_and_stays_up(ros_env, probe):
    commands, diagnostics = [], []
    probe.create_subscription(JointState, "/scara/joint_velocity_cmd", commands.append, 50)
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    features = probe.create_publisher(PointCloud2, "/features/stereo", 10)
    infos = [probe.create_publisher(CameraInfo, f"/stereo/{side}/camera_info_rect", qos_profile_sensor_data)
             for side in ("left", "right")]
    joints = probe.create_publisher(JointState, "/joint_states", 10)
    with node_process("ibvs_controller", "ibvs_controller_node", ros_env, ["-p", "enabled:=false"]) as process:
        assert wait_until(probe, lambda: features.get_subscription_count() > 0, 30.0), process.lines
        for info, tx in zip(infos, (0.0, -37.3)):
            info.publish(CameraInfo(width=640, height=480, p=[622.0, 0, 320, tx, 0, 622, 241, 0, 0, 0, 1, 0]))
        joints.publish(JointState(name=["shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint"],
                                  position=[0.2, 1.5, 0.05, math.nan]))
        for cloud in bad_clouds():
            count = len(commands)
            features.publish(cloud)
            assert wait_until(probe, lambda count=count: len(commands) > count, 10.0), process.lines
            assert not any(commands[-1].velocity), "zero motion on bad input"
        assert process.poll() is None

        def counted():
            return any(int({kv.key: kv.value for kv in s.values}.get("faults", 0)) >= 2
                       for d in diagnostics for s in d.status if s.name.startswith("ibvs_controller"))
        assert wait_until(probe, counted, 10.0)
    assert process.poll() == 0


@pytest.mark.parametrize("input_images", ["raw", "rectified"])
def test_the_tracker_drops_images_of_a_wrong_encoding_or_size_and_stays_up(ros_env, probe, input_images):
    diagnostics = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    stream = "image_raw" if input_images == "raw" else "image_rect"
    images = [probe.create_publisher(Image, f"/stereo/{side}/{stream}", qos_profile_sensor_data)
              for side in ("left", "right")]
    infos = [probe.create_publisher(CameraInfo, f"/stereo/{side}/camera_info_rect", qos_profile_sensor_data)
             for side in ("left", "right")]
    raw_infos = [probe.create_publisher(CameraInfo, f"/stereo/{side}/camera_info", qos_profile_sensor_data)
                 for side in ("left", "right")] if input_images == "raw" else []
    with node_process("feature_tracker", "feature_tracker_node", ros_env,
                      ["-p", f"input_images:={input_images}"]) as process:
        assert wait_until(probe, lambda: all(p.get_subscription_count() > 0 for p in images + infos + raw_infos),
                          30.0), process.lines
        for info, side in zip(infos, (0, 1)):
            info.publish(CameraInfo(width=640, height=480, p=[622.0, 0, 320, -37.3 * side, 0, 622, 241, 0, 0, 0, 1, 0]))
        raw_info = CameraInfo(width=640, height=480, k=[622.0, 0, 320, 0, 622, 241, 0, 0, 1], r=[1.0, 0, 0, 0, 1, 0, 0, 0, 1])
        for publisher in raw_infos:
            publisher.publish(raw_info)
        wait_until(probe, lambda: False, 0.5)
        cases = (("yuv422_weird", 640, 1280, 1280 * 480), ("mono8", 640, 640, 100), ("mono8", 320, 320, 320 * 480))
        for k, (encoding, width, step, size) in enumerate(cases * 2):
            for side, (image, info) in enumerate(zip(images, infos)):
                header = Header()
                header.stamp.sec = k + 1
                info.publish(CameraInfo(header=header, width=640, height=480,
                                        p=[622.0, 0, 320, -37.3 * side, 0, 622, 241, 0, 0, 0, 1, 0]))
                for publisher in raw_infos[side:side + 1]:
                    publisher.publish(raw_info)
                w = width if side == 0 else 640
                image.publish(Image(header=header, height=480, width=w, encoding=encoding if side == 0 else "mono8",
                                    step=step if side == 0 else 640,
                                    data=bytes(size if side == 0 else 640 * 480)))
            wait_until(probe, lambda: False, 0.3)  # one pair at a time: the tracker keeps only the newest image

        def total(key):
            return sum(int(kv.value) for d in diagnostics for s in d.status if s.name.startswith("feature_tracker")
                       for kv in s.values if kv.key == key)
        assert wait_until(probe, lambda: total("bad_image") >= 2 and total("size_mismatch") >= 1, 15.0), \
            [(kv.key, kv.value) for d in diagnostics for s in d.status for kv in s.values]
        assert process.poll() is None
