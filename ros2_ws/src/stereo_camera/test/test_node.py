"""stereo_camera as a ROS process: files source with a real calibration, bad calibration, missing camera."""
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from ibvs_common.image_conversion import from_image_msg
from ibvs_common.stamps import stamp_to_seconds
from ibvs_testing import node_process, wait_until
from stereo_camera.calibrate import main as calibrate_main

SAMPLES = Path(__file__).with_name("data") / "opencv_stereo_pairs"


def test_files_source_publishes_rectified_pairs_with_one_stamp(ros_env, probe, tmp_path):
    assert calibrate_main(["--images", str(SAMPLES), "--square", "0.025", "--out", str(tmp_path)]) == 0
    received = {"left": [], "right": [], "info_right": []}
    arrivals = []
    for side in ("left", "right"):
        probe.create_subscription(Image, f"/stereo/{side}/image_rect",
                                  lambda m, s=side: (received[s].append(m), arrivals.append((m, time.time()))),
                                  qos_profile_sensor_data)
    probe.create_subscription(CameraInfo, "/stereo/right/camera_info_rect", received["info_right"].append,
                              qos_profile_sensor_data)
    params = ["-p", "source:=files", "-p", f"files_path:={SAMPLES}", "-p", "rate:=10.0",
              "-p", f"left_calibration:={tmp_path / 'left.yaml'}", "-p", f"right_calibration:={tmp_path / 'right.yaml'}",
              "-p", f"extrinsics:={tmp_path / 'extrinsics.yaml'}"]
    with node_process("stereo_camera", "stereo_camera_node", ros_env, params) as process:
        assert wait_until(probe, lambda: len(received["left"]) >= 3 and len(received["right"]) >= 3
                          and received["info_right"], 30.0), process.lines
    left_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in received["left"]}
    right_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in received["right"]}
    assert len(left_stamps & right_stamps) >= 2
    assert all(stamp_to_seconds(m.header.stamp) <= arrived for m, arrived in arrivals), "stamped before publishing"
    image = from_image_msg(received["left"][-1])
    assert image.shape == (480, 640) and received["left"][-1].encoding == "mono8"
    info = received["info_right"][-1]
    assert info.p[3] < 0
    assert abs(-info.p[3] / info.p[0] - 3.34 * 0.025) < 0.003
    assert list(info.d) == [0.0] * 5


def test_bad_calibration_stops_start_up_naming_the_field(ros_env, tmp_path):
    bad = tmp_path / "left.yaml"
    bad.write_text("image_width: 640\nimage_height: 480\n")
    params = ["-p", "source:=files", "-p", f"files_path:={SAMPLES}", "-p", f"left_calibration:={bad}",
              "-p", f"right_calibration:={bad}", "-p", f"extrinsics:={bad}"]
    with node_process("stereo_camera", "stereo_camera_node", ros_env, params) as process:
        assert process.wait(30.0) == 2
    output = "\n".join(process.lines)
    assert str(bad) in output and "camera_matrix" in output


def test_missing_usb_camera_is_reported_and_retried_without_crashing(ros_env, probe, tmp_path):
    assert calibrate_main(["--images", str(SAMPLES), "--square", "0.025", "--out", str(tmp_path)]) == 0
    diagnostics = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    params = ["-p", "source:=usb", "-p", "usb_left_device:=/dev/video_absent_0", "-p",
              "usb_right_device:=/dev/video_absent_1", "-p", "rate:=5.0",
              "-p", f"left_calibration:={tmp_path / 'left.yaml'}", "-p", f"right_calibration:={tmp_path / 'right.yaml'}",
              "-p", f"extrinsics:={tmp_path / 'extrinsics.yaml'}"]
    with node_process("stereo_camera", "stereo_camera_node", ros_env, params) as process:
        def reported():
            return any(s.level == s.ERROR and "does not open" in s.message and
                       int({kv.key: kv.value for kv in s.values}["camera_errors"]) >= 2
                       for d in diagnostics for s in d.status if s.name.startswith("stereo_camera"))
        assert wait_until(probe, reported, 30.0), process.lines
        assert process.poll() is None
    assert process.poll() == 0


def test_files_source_replays_two_videos(ros_env, probe, tmp_path):
    import cv2

    assert calibrate_main(["--images", str(SAMPLES), "--square", "0.025", "--out", str(tmp_path)]) == 0
    videos = []
    for side in ("left", "right"):
        path = tmp_path / f"{side}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (640, 480))
        for image in sorted(SAMPLES.glob(f"{side}0*.jpg"))[:4]:
            writer.write(cv2.imread(str(image)))
        writer.release()
        videos.append(str(path))
    grey, colour = [], []
    probe.create_subscription(Image, "/stereo/left/image_rect", grey.append, qos_profile_sensor_data)
    probe.create_subscription(Image, "/stereo/left/image_rect_color", colour.append, qos_profile_sensor_data)
    params = ["-p", "source:=files", "-p", f"files_path:={','.join(videos)}", "-p", "rate:=10.0",
              "-p", f"left_calibration:={tmp_path / 'left.yaml'}", "-p", f"right_calibration:={tmp_path / 'right.yaml'}",
              "-p", f"extrinsics:={tmp_path / 'extrinsics.yaml'}"]
    with node_process("stereo_camera", "stereo_camera_node", ros_env, params) as process:
        assert wait_until(probe, lambda: len(grey) >= 6 and len(colour) >= 3, 30.0), process.lines
    assert grey[-1].encoding == "mono8" and colour[-1].encoding == "bgr8" and colour[-1].width == 640
    pairs = [(g, c) for g in grey for c in colour if g.header.stamp == c.header.stamp]
    assert pairs, "colour and grey images of one pair share its stamp"
    expected = cv2.cvtColor(np.asarray(from_image_msg(pairs[-1][1])), cv2.COLOR_BGR2GRAY).astype(int)
    assert np.abs(from_image_msg(pairs[-1][0]).astype(int) - expected).mean() < 1.0, "the grey image is the colour one's"


def test_topics_source_subscribes_the_raw_images_only_while_a_rectified_image_is_wanted(ros_env, probe):
    from std_msgs.msg import Header

    from ibvs_common.image_conversion import to_image_msg

    fx, baseline = 400.0, 0.06
    publishers = {side: (probe.create_publisher(Image, f"/stereo/{side}/image_raw", qos_profile_sensor_data),
                         probe.create_publisher(CameraInfo, f"/stereo/{side}/camera_info", qos_profile_sensor_data))
                  for side in ("left", "right")}
    image = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)

    def publish_pair():
        stamp = probe.get_clock().now().to_msg()
        for side, (image_pub, info_pub) in publishers.items():
            header = Header(stamp=stamp, frame_id=f"{side}_camera_optical_frame")
            tx = -fx * baseline if side == "right" else 0.0
            image_pub.publish(to_image_msg(image, "rgb8", header))
            info_pub.publish(CameraInfo(header=header, width=320, height=240, distortion_model="plumb_bob",
                                        d=[0.0] * 5, k=[fx, 0.0, 160.0, 0.0, fx, 120.0, 0.0, 0.0, 1.0],
                                        r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                                        p=[fx, 0.0, 160.0, tx, 0.0, fx, 120.0, 0.0, 0.0, 0.0, 1.0, 0.0]))

    probe.create_timer(0.05, publish_pair)
    infos, rectified = [], []
    probe.create_subscription(CameraInfo, "/stereo/right/camera_info_rect", infos.append, qos_profile_sensor_data)
    with node_process("stereo_camera", "stereo_camera_node", ros_env) as process:
        assert wait_until(probe, lambda: len(infos) >= 5, 30.0), process.lines
        assert probe.count_subscribers("/stereo/left/image_raw") == 0, "raw images taken with nobody to rectify for"
        assert infos[-1].p[3] == -fx * baseline
        wanted = probe.create_subscription(Image, "/stereo/left/image_rect", rectified.append, qos_profile_sensor_data)
        assert wait_until(probe, lambda: len(rectified) >= 3, 30.0), process.lines
        assert probe.count_subscribers("/stereo/left/image_raw") == 1
        assert rectified[-1].encoding == "mono8" and rectified[-1].width == 320
        probe.destroy_subscription(wanted)
        assert wait_until(probe, lambda: probe.count_subscribers("/stereo/left/image_raw") == 0, 30.0), \
            "raw images still taken after the last rectified-image subscriber left"
