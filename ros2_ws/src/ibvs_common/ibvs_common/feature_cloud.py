"""The matched-features message: sensor_msgs/PointCloud2 with named fields, one point per feature.

Fields (little-endian, 40 bytes a point): ``id`` (int32, the target model's feature index), ``valid``
(int32, 1 when the feature was seen in both images and passed matching, else 0 with NaN ``x, y, z``),
``u_l, v_l, u_r, v_r`` (float32, rectified pixels; NaN in an image where the feature was not seen, so a
monocular reader can use a left-only feature), ``x, y, z`` (float32, metres, left rectified optical
frame), ``quality`` (float32, reserved for a per-feature score; 1.0 when valid). Every feature of the
target model is present, in model order, so a reader knows which are missing. ``height = 1``,
``is_dense = False`` when any feature is invalid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

FEATURE_DTYPE = np.dtype([("id", "<i4"), ("valid", "<i4"), ("u_l", "<f4"), ("v_l", "<f4"), ("u_r", "<f4"),
                          ("v_r", "<f4"), ("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("quality", "<f4")])
_DATATYPES = {"<i4": PointField.INT32, "<f4": PointField.FLOAT32}


class FeatureCloudError(ValueError):
    """A PointCloud2 does not carry the feature fields this product expects."""


@dataclass
class StereoFeatures:
    """Matched features of one stereo pair, as arrays of length N (the target model's feature count)."""

    ids: np.ndarray
    valid: np.ndarray
    left: np.ndarray
    right: np.ndarray
    points: np.ndarray

    @classmethod
    def empty(cls, count: int) -> "StereoFeatures":
        """N features, none valid."""
        nan2 = np.full((count, 2), np.nan)
        return cls(np.arange(count), np.zeros(count, bool), nan2.copy(), nan2.copy(), np.full((count, 3), np.nan))


def to_cloud(features: StereoFeatures, header: Header) -> PointCloud2:
    """Pack features into a PointCloud2 with the named fields."""
    records = np.zeros(len(features.ids), dtype=FEATURE_DTYPE)
    records["id"] = features.ids
    records["valid"] = features.valid.astype(np.int32)
    records["u_l"], records["v_l"] = features.left[:, 0], features.left[:, 1]
    records["u_r"], records["v_r"] = features.right[:, 0], features.right[:, 1]
    records["x"], records["y"], records["z"] = features.points.T
    records["quality"] = np.where(features.valid, 1.0, 0.0)
    fields = [PointField(name=name, offset=FEATURE_DTYPE.fields[name][1], datatype=_DATATYPES[FEATURE_DTYPE.fields[name][0].str],
                         count=1) for name in FEATURE_DTYPE.names]
    return PointCloud2(header=header, height=1, width=len(records), fields=fields, is_bigendian=False,
                       point_step=FEATURE_DTYPE.itemsize, row_step=FEATURE_DTYPE.itemsize * len(records),
                       data=records.tobytes(), is_dense=bool(features.valid.all()))


def from_cloud(msg: PointCloud2) -> StereoFeatures:
    """Unpack a feature cloud; raises :class:`FeatureCloudError` on a cloud of another layout."""
    names = [f.name for f in msg.fields]
    if names != list(FEATURE_DTYPE.names) or msg.point_step != FEATURE_DTYPE.itemsize or msg.is_bigendian:
        raise FeatureCloudError(f"not a feature cloud: fields {names}, point_step {msg.point_step}")
    count = msg.width * msg.height
    if len(msg.data) != count * FEATURE_DTYPE.itemsize:
        raise FeatureCloudError(f"feature cloud of {count} points carries {len(msg.data)} bytes")
    records = np.frombuffer(bytes(msg.data), dtype=FEATURE_DTYPE, count=count)
    return StereoFeatures(ids=records["id"].astype(int), valid=records["valid"] == 1,
                          left=np.column_stack([records["u_l"], records["v_l"]]).astype(float),
                          right=np.column_stack([records["u_r"], records["v_r"]]).astype(float),
                          points=np.column_stack([records["x"], records["y"], records["z"]]).astype(float))
