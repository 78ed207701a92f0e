"""Camera calibration files: the ROS camera_info YAML format and the stereo extrinsics.

camera_info YAML (the format of camera_calibration_parsers): ``image_width``, ``image_height``,
``camera_name``, ``camera_matrix``, ``distortion_model``, ``distortion_coefficients``,
``rectification_matrix``, ``projection_matrix``, each matrix as ``{rows, cols, data}``.
Stereo extrinsics YAML: ``rotation`` (3x3) and ``translation`` (3, metres) with ``X_right = R X_left + T``
(OpenCV's ``stereoCalibrate`` convention), plus ``image_width``/``image_height``.
Files are written atomically (temporary file, then rename): a crash never leaves half a calibration.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ibvs_core.errors import IbvsInputError
from ibvs_core.files import read_yaml_mapping, write_atomically


class CalibrationError(IbvsInputError):
    """A calibration file is missing or malformed (the message names the file and the field)."""


@dataclass(frozen=True)
class CameraCalibration:
    """One camera's calibration as in sensor_msgs/CameraInfo."""

    camera_name: str
    width: int
    height: int
    camera_matrix: np.ndarray
    distortion_model: str
    distortion: np.ndarray
    rectification: np.ndarray
    projection: np.ndarray


@dataclass(frozen=True)
class StereoExtrinsics:
    """Pose of the right camera relative to the left: ``X_right = rotation @ X_left + translation``."""

    rotation: np.ndarray
    translation: np.ndarray

    @property
    def baseline(self) -> float:
        """Distance between the optical centres (m)."""
        return float(np.linalg.norm(self.translation))


def _matrix(path: Path, data: dict, field: str, shape: tuple[int, int] | None) -> np.ndarray:
    entry = data.get(field)
    if not isinstance(entry, dict) or "data" not in entry:
        raise CalibrationError(f"{path}: field '{field}' missing or not {{rows, cols, data}}")
    try:
        values = np.asarray(entry["data"], dtype=float)
        rows, cols = int(entry.get("rows", 1)), int(entry.get("cols", values.size))
        matrix = values.reshape(rows, cols)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: field '{field}' is malformed ({exc})") from exc
    if shape is not None and matrix.shape != shape:
        raise CalibrationError(f"{path}: field '{field}' must be {shape[0]}x{shape[1]}, got {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise CalibrationError(f"{path}: field '{field}' contains NaN or inf")
    return matrix


def load_camera_info_yaml(path: str | Path) -> CameraCalibration:
    """Read and check a camera_info YAML file."""
    path = Path(path)
    data = read_yaml_mapping(path, CalibrationError, "calibration file")
    for field in ("image_width", "image_height"):
        if not isinstance(data.get(field), int) or data[field] <= 0:
            raise CalibrationError(f"{path}: field '{field}' missing or not a positive integer")
    camera_matrix = _matrix(path, data, "camera_matrix", (3, 3))
    if camera_matrix[0, 0] <= 0 or camera_matrix[1, 1] <= 0:
        raise CalibrationError(f"{path}: field 'camera_matrix' has non-positive focal lengths")
    model = data.get("distortion_model", "plumb_bob")
    if model not in ("plumb_bob", "rational_polynomial"):
        raise CalibrationError(f"{path}: field 'distortion_model' {model!r} is not plumb_bob or rational_polynomial")
    return CameraCalibration(
        camera_name=str(data.get("camera_name", path.stem)), width=data["image_width"], height=data["image_height"],
        camera_matrix=camera_matrix, distortion_model=model,
        distortion=_matrix(path, data, "distortion_coefficients", None).reshape(-1),
        rectification=_matrix(path, data, "rectification_matrix", (3, 3)),
        projection=_matrix(path, data, "projection_matrix", (3, 4)))


def load_extrinsics_yaml(path: str | Path) -> StereoExtrinsics:
    """Read and check a stereo extrinsics YAML file."""
    path = Path(path)
    data = read_yaml_mapping(path, CalibrationError, "calibration file")
    rotation = _matrix(path, data, "rotation", (3, 3))
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0.0:
        raise CalibrationError(f"{path}: field 'rotation' is not a rotation matrix")
    translation = _matrix(path, data, "translation", None).reshape(-1)
    if translation.size != 3 or np.linalg.norm(translation) <= 0.0:
        raise CalibrationError(f"{path}: field 'translation' must be 3 numbers with a non-zero baseline")
    return StereoExtrinsics(rotation, translation)


def _yaml_matrix(matrix: np.ndarray) -> dict:
    matrix = np.atleast_2d(matrix)
    return {"rows": int(matrix.shape[0]), "cols": int(matrix.shape[1]),
            "data": [float(v) for v in matrix.reshape(-1)]}


def save_camera_info_yaml(calibration: CameraCalibration, path: str | Path) -> None:
    """Write a camera_info YAML file (atomically)."""
    data = {"image_width": calibration.width, "image_height": calibration.height,
            "camera_name": calibration.camera_name, "camera_matrix": _yaml_matrix(calibration.camera_matrix),
            "distortion_model": calibration.distortion_model,
            "distortion_coefficients": _yaml_matrix(calibration.distortion.reshape(1, -1)),
            "rectification_matrix": _yaml_matrix(calibration.rectification),
            "projection_matrix": _yaml_matrix(calibration.projection)}
    write_atomically(path, yaml.safe_dump(data, sort_keys=False))


def save_extrinsics_yaml(extrinsics: StereoExtrinsics, width: int, height: int, path: str | Path) -> None:
    """Write a stereo extrinsics YAML file (atomically)."""
    data = {"image_width": width, "image_height": height, "rotation": _yaml_matrix(extrinsics.rotation),
            "translation": _yaml_matrix(extrinsics.translation.reshape(1, 3)),
            "baseline": extrinsics.baseline}
    write_atomically(path, yaml.safe_dump(data, sort_keys=False))

