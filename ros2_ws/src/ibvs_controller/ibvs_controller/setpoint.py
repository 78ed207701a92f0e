"""Desired features p* (the set-point of the paper's title): recorded once at the grasp pose, saved, loaded.

A set-point file (YAML, written atomically) holds, per feature of the target model in model order, the
rectified left and right pixels and the triangulated point (left rectified optical frame), plus the
target model, the calibration id of the stereo rig it was taught with, how it was made and when.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ibvs_controller.interaction import stack_features
from ibvs_core.errors import IbvsInputError
from ibvs_core.files import read_yaml_mapping, write_atomically


class SetPointError(IbvsInputError):
    """A set-point file is missing or malformed, or a set-point cannot be taught from the current view."""


@dataclass(frozen=True)
class SetPoint:
    """Desired features of one target."""

    left: np.ndarray
    right: np.ndarray
    points: np.ndarray
    target_model: str
    calibration_id: str = ""
    source: str = "taught"
    created: str = ""

    @property
    def count(self) -> int:
        """Number of features."""
        return len(self.left)

    def feature_vector(self, mode: str) -> np.ndarray:
        """``s*``: ``(u, v)`` per point (mono, left camera) or ``(u_l, v_l, u_r, v_r)`` per point (stereo)."""
        return stack_features(self.left, self.right, mode)


def save_setpoint(setpoint: SetPoint, path: str | Path) -> None:
    """Write the set-point YAML atomically."""
    data = {"target_model": setpoint.target_model, "calibration_id": setpoint.calibration_id,
            "source": setpoint.source, "created": setpoint.created or time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "features": [{"id": i, "u_l": float(lp[0]), "v_l": float(lp[1]), "u_r": float(rp[0]), "v_r": float(rp[1]),
                          "x": float(p[0]), "y": float(p[1]), "z": float(p[2])}
                         for i, (lp, rp, p) in enumerate(zip(setpoint.left, setpoint.right, setpoint.points))]}
    write_atomically(path, yaml.safe_dump(data, sort_keys=False))


def load_setpoint(path: str | Path) -> SetPoint:
    """Read and check a set-point YAML; errors name the file and the field."""
    path = Path(path)
    data = read_yaml_mapping(path, SetPointError, "set-point")
    if not isinstance(data.get("features"), list) or not data["features"]:
        raise SetPointError(f"{path}: field 'features' missing or empty")
    rows = []
    for k, feature in enumerate(data["features"]):
        try:
            rows.append([float(feature[name]) for name in ("u_l", "v_l", "u_r", "v_r", "x", "y", "z")])
        except (KeyError, TypeError, ValueError) as exc:
            raise SetPointError(f"{path}: features[{k}] malformed ({exc!r})") from exc
    table = np.array(rows)
    if not np.all(np.isfinite(table)):
        raise SetPointError(f"{path}: features contain NaN or inf")
    if np.any(table[:, 6] <= 0.0) or np.any(table[:, 0] - table[:, 2] <= 0.0):
        raise SetPointError(f"{path}: features need positive depth and disparity")
    return SetPoint(left=table[:, 0:2], right=table[:, 2:4], points=table[:, 4:7],
                    target_model=str(data.get("target_model", "")), calibration_id=str(data.get("calibration_id", "")),
                    source=str(data.get("source", "")), created=str(data.get("created", "")))
