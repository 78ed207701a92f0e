"""Stereo rectification with maps computed once (``initUndistortRectifyMap``), ``remap`` per frame.

A side whose map is the identity (no distortion, already row-aligned, same projection: the simulator's
parallel rig) is passed through: ``remap`` would copy it pixel for pixel, at ~1-2 ms a 640x480 image here.

Works for parallel and verged (toed-in) rigs: ``stereoRectify`` rotates both cameras onto a common
plane parallel to the baseline. The rectified pair is described by pinhole ``P`` matrices with the
right one carrying ``Tx = -fx * baseline`` (REP / camera_info convention).
"""
from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from scara_description.camera import rectified_pair_id
from stereo_camera.calibration_io import CalibrationError, CameraCalibration, StereoExtrinsics


class StereoRectifier:
    """Rectifies image pairs of one calibrated stereo rig."""

    def __init__(self, left: CameraCalibration, right: CameraCalibration, extrinsics: StereoExtrinsics,
                 alpha: float = 0.0) -> None:
        if (left.width, left.height) != (right.width, right.height):
            raise CalibrationError(f"left ({left.width}x{left.height}) and right ({right.width}x{right.height}) "
                                   "calibrations have different image sizes")
        self.size = (left.width, left.height)
        r1, r2, p1, p2, self.q, _, _ = cv2.stereoRectify(
            left.camera_matrix, left.distortion, right.camera_matrix, right.distortion, self.size,
            extrinsics.rotation, extrinsics.translation.reshape(3, 1), flags=cv2.CALIB_ZERO_DISPARITY, alpha=alpha)
        self.left_rotation, self.right_rotation = r1, r2
        self.left_projection, self.right_projection = p1, p2
        self._maps = [cv2.initUndistortRectifyMap(cal.camera_matrix, cal.distortion, rot, proj, self.size,
                                                  cv2.CV_16SC2)
                      for cal, rot, proj in ((left, r1, p1), (right, r2, p2))]
        grid = np.dstack(np.meshgrid(np.arange(self.size[0]), np.arange(self.size[1]))).astype(np.int16)
        self.identity = tuple(bool(np.array_equal(m1, grid) and not m2.any()) for m1, m2 in self._maps)
        self._calibrations = (left, right)

    @property
    def baseline(self) -> float:
        """Baseline of the rectified pair (m), from ``Tx = -fx * b``."""
        return float(-self.right_projection[0, 3] / self.right_projection[0, 0])

    @property
    def pair_id(self) -> str:
        """Fingerprint of the rectified pair (:func:`scara_description.camera.rectified_pair_id`)."""
        return rectified_pair_id(self.left_projection, self.right_projection)

    @property
    def fx(self) -> float:
        """Focal length of the rectified pair (px)."""
        return float(self.left_projection[0, 0])

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rectified left and right images (same size and type as the inputs; an identity side's is its input)."""
        for name, image in (("left", left), ("right", right)):
            if image.shape[1::-1] != self.size:
                raise CalibrationError(f"{name} image is {image.shape[1]}x{image.shape[0]}, "
                                       f"calibration is {self.size[0]}x{self.size[1]}")
        return tuple(image if identity else cv2.remap(image, m1, m2, cv2.INTER_LINEAR)
                     for image, (m1, m2), identity in zip((left, right), self._maps, self.identity))

    def rectified_calibrations(self) -> tuple[CameraCalibration, CameraCalibration]:
        """camera_info of the rectified images: no distortion, the rectified P (K = P[:3, :3]), and R the rotation
        from the camera's optical frame to the rectified one (what the controller needs of a verged rig)."""
        left, right = self.raw_calibrations()
        return tuple(replace(cal, camera_matrix=cal.projection[:, :3].copy(), distortion_model="plumb_bob",
                             distortion=np.zeros(5)) for cal in (left, right))

    def raw_calibrations(self) -> tuple[CameraCalibration, CameraCalibration]:
        """camera_info of the raw images, as ROS has it: each camera's K and D, with the rectifying R and P."""
        left, right = (replace(cal, rectification=rotation.copy(), projection=projection)
                       for cal, rotation, projection in zip(self._calibrations, (self.left_rotation, self.right_rotation),
                                                            (self.left_projection, self.right_projection)))
        return left, right

    def rectify_points(self, side: str, pixels: np.ndarray) -> np.ndarray:
        """Raw pixels (Nx2) of one camera mapped to the rectified image (for epipolar error checks)."""
        index = 0 if side == "left" else 1
        cal = self._calibrations[index]
        rotation = (self.left_rotation, self.right_rotation)[index]
        projection = (self.left_projection, self.right_projection)[index]
        points = cv2.undistortPoints(np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2), cal.camera_matrix,
                                     cal.distortion, R=rotation, P=projection)
        return points.reshape(-1, 2)
