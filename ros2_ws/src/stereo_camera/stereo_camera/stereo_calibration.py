"""Stereo calibration from chessboard or ChArUco views (OpenCV), with the figures a lab needs to trust it."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stereo_camera.calibration_io import CalibrationError, CameraCalibration, StereoExtrinsics
from stereo_camera.rectification import StereoRectifier

SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)


@dataclass(frozen=True)
class Board:
    """A calibration target: ``chessboard`` (inner corners cols x rows) or ``charuco`` (squares x, y)."""

    kind: str = "chessboard"
    cols: int = 9
    rows: int = 6
    square: float = 0.025
    marker: float = 0.018
    dictionary: str = "DICT_4X4_50"

    def detect(self, grey: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``(ids, pixels)`` of the board's corners found in a greyscale image, or None."""
        if self.kind == "chessboard":
            found, corners = cv2.findChessboardCorners(grey, (self.cols, self.rows),
                                                       cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not found:
                return None
            corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), SUBPIX_CRITERIA)
            return np.arange(self.cols * self.rows), corners.reshape(-1, 2)
        if self.kind == "charuco":
            detector = cv2.aruco.CharucoDetector(self._charuco_board())
            corners, ids, _, _ = detector.detectBoard(grey)
            if ids is None or len(ids) < 6:
                return None
            return ids.reshape(-1), corners.reshape(-1, 2)
        raise CalibrationError(f"unknown board kind {self.kind!r}: use chessboard or charuco")

    def _charuco_board(self):
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square, self.marker, dictionary)

    def object_points(self, ids: np.ndarray) -> np.ndarray:
        """3D board coordinates (metres, z = 0) of the corners with ``ids``."""
        if self.kind == "charuco":
            return self._charuco_board().getChessboardCorners()[ids].astype(np.float32)
        grid = np.zeros((self.cols * self.rows, 3), np.float32)
        grid[:, :2] = np.mgrid[0:self.cols, 0:self.rows].T.reshape(-1, 2) * self.square
        return grid[ids]


@dataclass(frozen=True)
class StereoCalibrationResult:
    """Calibrations, extrinsics and the quality figures of one calibration run."""

    left: CameraCalibration
    right: CameraCalibration
    extrinsics: StereoExtrinsics
    pairs_used: int
    left_rms_px: float
    right_rms_px: float
    stereo_rms_px: float
    epipolar_rms_px: float
    epipolar_max_px: float

    def report(self) -> dict:
        """The figures as a plain dict (written next to the calibration files)."""
        return {"pairs_used": self.pairs_used, "left_rms_px": self.left_rms_px, "right_rms_px": self.right_rms_px,
                "stereo_rms_px": self.stereo_rms_px, "baseline_m": self.extrinsics.baseline,
                "epipolar_rms_px": self.epipolar_rms_px, "epipolar_max_px": self.epipolar_max_px}


def _to_calibration(name: str, size: tuple[int, int], matrix: np.ndarray, distortion: np.ndarray) -> CameraCalibration:
    projection = np.hstack([matrix, np.zeros((3, 1))])
    return CameraCalibration(name, size[0], size[1], matrix, "plumb_bob", distortion.reshape(-1)[:5],
                             np.eye(3), projection)


def calibrate_stereo(pairs: list[tuple[np.ndarray, np.ndarray]], board: Board,
                     names: tuple[str, str] = ("left", "right")) -> StereoCalibrationResult:
    """Calibrate both cameras and their extrinsics from image pairs showing ``board`` in both views."""
    if not pairs:
        raise CalibrationError("no image pairs given")
    size = pairs[0][0].shape[1::-1]
    object_points, left_points, right_points = [], [], []
    for left, right in pairs:
        grey = [cv2.cvtColor(i, cv2.COLOR_BGR2GRAY) if i.ndim == 3 else i for i in (left, right)]
        if grey[0].shape[1::-1] != size or grey[1].shape[1::-1] != size:
            raise CalibrationError("all images must have the same size")
        found_left, found_right = board.detect(grey[0]), board.detect(grey[1])
        if found_left is None or found_right is None:
            continue
        common = np.intersect1d(found_left[0], found_right[0])
        if common.size < 6:
            continue
        object_points.append(board.object_points(common))
        left_points.append(found_left[1][np.searchsorted(found_left[0], common)].astype(np.float32))
        right_points.append(found_right[1][np.searchsorted(found_right[0], common)].astype(np.float32))
    if len(object_points) < 3:
        raise CalibrationError(f"the board was found in both images of only {len(object_points)} pairs (need 3)")
    left_rms, k_left, d_left, _, _ = cv2.calibrateCamera(object_points, left_points, size, None, None)
    right_rms, k_right, d_right, _, _ = cv2.calibrateCamera(object_points, right_points, size, None, None)
    stereo_rms, k_left, d_left, k_right, d_right, rotation, translation, _, _ = cv2.stereoCalibrate(
        object_points, left_points, right_points, k_left, d_left, k_right, d_right, size,
        flags=cv2.CALIB_USE_INTRINSIC_GUESS, criteria=SUBPIX_CRITERIA)
    left = _to_calibration(names[0], size, k_left, d_left)
    right = _to_calibration(names[1], size, k_right, d_right)
    extrinsics = StereoExtrinsics(rotation, translation.reshape(-1))
    rectifier = StereoRectifier(left, right, extrinsics)
    rows = [rectifier.rectify_points("left", lp)[:, 1] - rectifier.rectify_points("right", rp)[:, 1]
            for lp, rp in zip(left_points, right_points)]
    epipolar = np.concatenate(rows)
    return StereoCalibrationResult(left, right, extrinsics, len(object_points), float(left_rms), float(right_rms),
                                   float(stereo_rms), float(np.sqrt(np.mean(epipolar ** 2))),
                                   float(np.abs(epipolar).max()))
