"""Geometry of the eye-in-hand stereo rig mounted on the SCARA flange.

Frames: the rig frame sits midway between the two optical centres, with the optical axes' bisector as
its z axis (pointing out of the lenses, i.e. down toward the table when the flange points down), x from
the left camera to the right one, y completing a right-handed frame (image down). The left camera is at
``-baseline/2`` along x, the right camera at ``+baseline/2``. A verged (toed-in) rig turns each camera
by half the verge angle about its y axis toward the other camera's axis; 0 gives a parallel rig.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ibvs_core.errors import IbvsInputError
from scara_description.camera import PinholeCamera
from scara_description.transforms import homogeneous, invert_transform, rot_y

C920_640x480 = PinholeCamera(fx=622.0, fy=622.0, cx=320.0, cy=241.0, width=640, height=480)


def default_mount() -> np.ndarray:
    """Rig frame in the flange frame: optical axes along the flange z axis, 6 cm beside the tool axis."""
    return homogeneous(np.eye(3), np.array([0.0, 0.06, 0.0]))


@dataclass(frozen=True)
class StereoRig:
    """Two identical pinhole cameras on a common mount (the paper's Logitech pair by default)."""

    camera: PinholeCamera = C920_640x480
    baseline: float = 0.06
    verge_angle: float = 0.0
    flange_to_rig: np.ndarray = field(default_factory=default_mount)

    def __post_init__(self) -> None:
        if not np.isfinite(self.baseline) or self.baseline <= 0.0:
            raise IbvsInputError(f"stereo baseline must be positive, got {self.baseline}")
        if not np.isfinite(self.verge_angle) or not 0.0 <= self.verge_angle < np.pi / 2:
            raise IbvsInputError(f"verge angle must be in [0, pi/2), got {self.verge_angle}")

    @property
    def is_parallel(self) -> bool:
        """True when both optical axes are parallel (no toe-in)."""
        return self.verge_angle == 0.0

    @property
    def rig_to_left(self) -> np.ndarray:
        """Left optical frame in the rig frame."""
        return homogeneous(rot_y(self.verge_angle / 2.0), np.array([-self.baseline / 2.0, 0.0, 0.0]))

    @property
    def rig_to_right(self) -> np.ndarray:
        """Right optical frame in the rig frame."""
        return homogeneous(rot_y(-self.verge_angle / 2.0), np.array([self.baseline / 2.0, 0.0, 0.0]))

    @property
    def left_to_right(self) -> np.ndarray:
        """Right optical frame expressed in the left optical frame (``T_left_right``)."""
        return invert_transform(self.rig_to_left) @ self.rig_to_right

    @property
    def flange_to_left(self) -> np.ndarray:
        """Left optical frame in the flange frame."""
        return self.flange_to_rig @ self.rig_to_left

    @property
    def flange_to_right(self) -> np.ndarray:
        """Right optical frame in the flange frame."""
        return self.flange_to_rig @ self.rig_to_right
