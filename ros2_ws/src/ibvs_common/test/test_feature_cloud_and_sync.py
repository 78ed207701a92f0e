"""Feature clouds round-trip with their named fields; the synchronizer pairs identical stamps only."""
import numpy as np
import pytest
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from ibvs_common.feature_cloud import FeatureCloudError, from_cloud, to_cloud
from ibvs_common.synchronizer import ExactTimeSynchronizer
from ibvs_core.features import StereoFeatures


def test_feature_cloud_round_trip_keeps_missing_features():
    features = StereoFeatures.empty(4)
    features.valid[[0, 2]] = True
    features.left[[0, 2]] = [[10.5, 20.25], [30.0, 40.0]]
    features.right[[0, 2]] = [[5.5, 20.25], [25.0, 40.0]]
    features.points[[0, 2]] = [[0.01, 0.02, 0.3], [0.03, 0.04, 0.25]]
    msg = to_cloud(features, Header(frame_id="left_camera_optical_frame"))
    assert [f.name for f in msg.fields] == ["id", "valid", "u_l", "v_l", "u_r", "v_r", "x", "y", "z", "quality"]
    assert msg.width == 4 and not msg.is_dense
    back = from_cloud(msg)
    np.testing.assert_array_equal(back.valid, [True, False, True, False])
    np.testing.assert_allclose(back.left[0], [10.5, 20.25])
    np.testing.assert_allclose(back.points[2], [0.03, 0.04, 0.25], rtol=1e-6)
    assert np.isnan(back.points[1]).all()


def test_a_foreign_cloud_is_refused():
    msg = to_cloud(StereoFeatures.empty(2), Header())
    msg.fields = msg.fields[:3]
    with pytest.raises(FeatureCloudError):
        from_cloud(msg)


def image(sec, nanosec=0):
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


def test_synchronizer_pairs_by_identical_stamps_and_drops_incomplete_sets():
    pairs = []
    sync = ExactTimeSynchronizer(["left", "right"], lambda left, right: pairs.append((left, right)), queue_size=3)
    sync.add("left", image(1))
    sync.add("left", image(2))
    sync.add("right", image(2, 5))
    assert pairs == []
    sync.add("right", image(2))
    assert len(pairs) == 1 and pairs[0][0].header.stamp.sec == 2
    assert sync.dropped == 1


def test_prediction_cloud_round_trip_carries_velocity_sigma_and_tracking():
    from ibvs_common.feature_cloud import from_prediction_cloud, to_prediction_cloud
    from ibvs_core.features import TargetPrediction

    features = StereoFeatures.empty(3)
    features.valid[:2] = True
    features.left[:2] = [[100.0, 120.0], [140.0, 125.0]]
    features.right[:2] = [[60.0, 120.0], [101.0, 125.0]]
    features.points[:2] = [[0.01, 0.02, 0.2], [0.03, 0.02, 0.21]]
    prediction = TargetPrediction(features, np.array([[3.0, -4.0], [1.0, 2.0], [0.0, 0.0]]),
                                  np.array([[3.5, -4.0], [1.5, 2.0], [0.0, 0.0]]), np.array([0.001, 0.002, np.nan]),
                                  np.array([True, False, False]))
    msg = to_prediction_cloud(prediction, Header(frame_id="left_camera_optical_frame"))
    assert [f.name for f in msg.fields][-5:] == ["du_l", "dv_l", "du_r", "dv_r", "sigma"]
    back = from_prediction_cloud(msg)
    np.testing.assert_allclose(back.velocity_left, prediction.velocity_left)
    np.testing.assert_allclose(back.velocity_right[1], [1.5, 2.0])
    np.testing.assert_array_equal(back.tracked, [True, False, False])
    np.testing.assert_allclose(back.sigma[:2], [0.001, 0.002], rtol=1e-6)
    np.testing.assert_allclose(back.features.left[:2], features.left[:2])
    with pytest.raises(FeatureCloudError):
        from_cloud(msg)
    with pytest.raises(FeatureCloudError):
        from_prediction_cloud(to_cloud(features, Header()))


def test_ros2msg_definitions_are_complete_and_readable_by_an_independent_decoder():
    """The schema the recorder writes lets mcap_ros2 (not our code) decode our CDR bytes."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import serialize_message

    from ibvs_common.msg_definitions import full_definition, nested_types

    assert nested_types("sensor_msgs/msg/PointCloud2") == ["std_msgs/Header", "sensor_msgs/PointField"]
    definition = full_definition("diagnostic_msgs/msg/DiagnosticArray")
    assert definition.count("MSG: ") == 4 and "MSG: diagnostic_msgs/KeyValue" in definition
    features = StereoFeatures.empty(2)
    features.valid[0] = True
    features.left[0] = [12.5, 30.0]
    msg = to_cloud(features, Header(frame_id="left_camera_optical_frame"))
    schema = Schema(id=1, name="sensor_msgs/msg/PointCloud2", encoding="ros2msg",
                    data=full_definition("sensor_msgs/msg/PointCloud2").encode())
    decoded = DecoderFactory().decoder_for("cdr", schema)(serialize_message(msg))
    assert decoded.header.frame_id == "left_camera_optical_frame"
    assert [f.name for f in decoded.fields] == [f.name for f in msg.fields]
    assert bytes(decoded.data) == bytes(msg.data)
