"""The message form of :mod:`ibvs_core.features`: sensor_msgs/PointCloud2 with named fields, one point a feature.

Fields (little-endian, 40 bytes a point): ``id`` (int32, the target model's feature index), ``valid``
(int32, 1 when the feature was seen in both images and passed matching, else 0 with NaN ``x, y, z``),
``u_l, v_l, u_r, v_r`` (float32, rectified pixels; NaN in an image where the feature was not seen, so a
monocular reader can use a left-only feature), ``x, y, z`` (float32, metres, left rectified optical
frame), ``quality`` (float32, reserved for a per-feature score; 1.0 when valid). Every feature of the
target model is present, in model order, so a reader knows which are missing. ``height = 1``,
``is_dense = False`` when any feature is invalid.

The target predictor's message (``/target/prediction``) has the same fields, holding the features
*predicted* at the look-ahead time, followed by ``du_l, dv_l, du_r, dv_r`` (float32, px/s: the image
velocity the target's own motion gives the feature, camera held still: the ``de/dt`` of Eq. 29-30) and
``sigma`` (float32, m: the estimator's standard deviation of the feature's table position); there
``quality`` is 1.0 for a tracked feature and 0.0 for one passed through untracked (velocity 0).
"""
from __future__ import annotations

import functools

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from ibvs_core.errors import IbvsInputError
from ibvs_core.features import StereoFeatures, TargetPrediction

FEATURE_DTYPE = np.dtype([("id", "<i4"), ("valid", "<i4"), ("u_l", "<f4"), ("v_l", "<f4"), ("u_r", "<f4"),
                          ("v_r", "<f4"), ("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("quality", "<f4")])
PREDICTION_DTYPE = np.dtype(FEATURE_DTYPE.descr + [("du_l", "<f4"), ("dv_l", "<f4"), ("du_r", "<f4"),
                                                    ("dv_r", "<f4"), ("sigma", "<f4")])
_DATATYPES = {"<i4": PointField.INT32, "<f4": PointField.FLOAT32}


class FeatureCloudError(IbvsInputError):
    """A PointCloud2 does not carry the feature fields this product expects."""


def _records(features: StereoFeatures, dtype: np.dtype) -> np.ndarray:
    records = np.zeros(len(features.ids), dtype=dtype)
    records["id"] = features.ids
    records["valid"] = features.valid.astype(np.int32)
    records["u_l"], records["v_l"] = features.left[:, 0], features.left[:, 1]
    records["u_r"], records["v_r"] = features.right[:, 0], features.right[:, 1]
    records["x"], records["y"], records["z"] = features.points.T
    records["quality"] = np.where(features.valid, 1.0, 0.0)
    return records


@functools.lru_cache(maxsize=4)
def _fields(dtype: np.dtype) -> tuple[PointField, ...]:
    """The PointFields of a record layout, made once (a PointField costs ~10 us to build in Python)."""
    return tuple(PointField(name=name, offset=dtype.fields[name][1], datatype=_DATATYPES[dtype.fields[name][0].str],
                            count=1) for name in dtype.names)


def _pack(records: np.ndarray, header: Header, dense: bool) -> PointCloud2:
    dtype = records.dtype
    return PointCloud2(header=header, height=1, width=len(records), fields=list(_fields(dtype)), is_bigendian=False,
                       point_step=dtype.itemsize, row_step=dtype.itemsize * len(records), data=records.tobytes(),
                       is_dense=dense)


def _unpack(msg: PointCloud2, dtype: np.dtype, what: str) -> np.ndarray:
    names = [f.name for f in msg.fields]
    if names != list(dtype.names) or msg.point_step != dtype.itemsize or msg.is_bigendian:
        raise FeatureCloudError(f"not a {what}: fields {names}, point_step {msg.point_step}")
    count = msg.width * msg.height
    if len(msg.data) != count * dtype.itemsize:
        raise FeatureCloudError(f"{what} of {count} points carries {len(msg.data)} bytes")
    return np.frombuffer(bytes(msg.data), dtype=dtype, count=count)


def _features(records: np.ndarray) -> StereoFeatures:
    return StereoFeatures(ids=records["id"].astype(int), valid=records["valid"] == 1,
                          left=np.column_stack([records["u_l"], records["v_l"]]).astype(float),
                          right=np.column_stack([records["u_r"], records["v_r"]]).astype(float),
                          points=np.column_stack([records["x"], records["y"], records["z"]]).astype(float))


def to_cloud(features: StereoFeatures, header: Header) -> PointCloud2:
    """Pack features into a PointCloud2 with the named fields."""
    return _pack(_records(features, FEATURE_DTYPE), header, bool(features.valid.all()))


def from_cloud(msg: PointCloud2) -> StereoFeatures:
    """Unpack a feature cloud; raises :class:`FeatureCloudError` on a cloud of another layout."""
    return _features(_unpack(msg, FEATURE_DTYPE, "feature cloud"))


def to_prediction_cloud(prediction: TargetPrediction, header: Header) -> PointCloud2:
    """Pack the predictor's estimate into a PointCloud2 (the feature fields, then velocity and sigma)."""
    records = _records(prediction.features, PREDICTION_DTYPE)
    records["quality"] = np.where(prediction.tracked, 1.0, 0.0)
    records["du_l"], records["dv_l"] = prediction.velocity_left.T
    records["du_r"], records["dv_r"] = prediction.velocity_right.T
    records["sigma"] = prediction.sigma
    return _pack(records, header, bool(prediction.features.valid.all()))


def from_prediction_cloud(msg: PointCloud2) -> TargetPrediction:
    """Unpack a prediction cloud; raises :class:`FeatureCloudError` on a cloud of another layout."""
    records = _unpack(msg, PREDICTION_DTYPE, "prediction cloud")
    return TargetPrediction(features=_features(records),
                            velocity_left=np.column_stack([records["du_l"], records["dv_l"]]).astype(float),
                            velocity_right=np.column_stack([records["du_r"], records["dv_r"]]).astype(float),
                            sigma=records["sigma"].astype(float), tracked=records["quality"] == 1.0)
