"""Target motion estimated on the table plane and predicted back into the rectified stereo images.

Why the table plane and not the image: a feature's image motion is the target's motion plus the motion
the camera's own twist causes (Eq. 29: ``de/dt = J u_c + de/dt_target``). Eq. 32 separates the two by
subtracting ``J u_c`` in the image, which needs the commanded twist, the interaction matrix and a
difference of noisy errors, and leaves the estimator a target motion that looks different at every
camera pose. Mapping each triangulated feature through forward kinematics removes the ego-motion
exactly (up to calibration), and there the part's own motion is what the scenarios and the paper's
CTRV model describe: lines and arcs on a plane, in metres and seconds.

Per frame: the camera pose at the image stamp (``base_T_camera``, forward kinematics of the joint state at
that stamp), each matched feature to the base frame, its ``(x, y)`` into its estimator and its height into
a running mean. The measurement's covariance is the pixel noise (``pixel_std``) propagated through the
triangulation and the camera's rotation, so a feature seen from close by (a descending pick) counts for more
than one seen from afar, and the filters are told the same noise at every resolution (``pixel_std`` 0: the
fixed ``measurement_std``). Prediction at ``t``: each estimator's position and velocity at ``t``, seen from
the camera at its pose at ``t``: pixels in both images and the image velocity of the target's motion alone
(camera held still), ``d/dt (fx X/Z + cx) = fx (dX Z - X dZ) / Z^2`` (and the same with ``X - b`` on the
right).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibvs_core.features import StereoFeatures, TargetPrediction
from scara_description.camera import PinholeCamera
from scara_description.transforms import invert_transform
from scara_description.triangulation import rectified_point_covariance
from target_predictor.estimators import EstimatorSettings, InteractingMultipleModel, Update, make_estimator

HEIGHT_SMOOTHING = 0.1


@dataclass(frozen=True)
class FrameReport:
    """What a frame did to the tracks."""

    updates: tuple[Update, ...]

    @property
    def accepted(self) -> int:
        """Measurements folded in."""
        return sum(u.accepted for u in self.updates)

    @property
    def rejected(self) -> int:
        """Measurements gated out as outliers."""
        return len(self.updates) - self.accepted

    @property
    def mean_nis(self) -> float:
        """Mean normalized innovation squared of the frame (0 without updates)."""
        return float(np.mean([u.nis for u in self.updates])) if self.updates else 0.0

    @property
    def mean_innovation(self) -> float:
        """Mean innovation length (m)."""
        return float(np.mean([np.linalg.norm(u.innovation) for u in self.updates])) if self.updates else 0.0


class TableTracker:
    """One estimator per target feature on the table plane (the estimator is switchable by name)."""

    def __init__(self, estimator: str, count: int, settings: EstimatorSettings | None = None) -> None:
        self.count = count
        self.resets = 0
        self._tracks: list = []
        self.configure(estimator, settings or EstimatorSettings())

    def configure(self, estimator: str, settings: EstimatorSettings) -> None:
        """Start over with another estimator or other settings (raises IbvsInputError on an unknown name)."""
        tracks = [make_estimator(estimator, settings) for _ in range(self.count)]
        self.resets += sum(track.initialized + track.resets for track in self._tracks)
        self.estimator, self.settings, self._tracks = estimator, settings, tracks
        self._heights = np.full(self.count, np.nan)

    @property
    def reset_count(self) -> int:
        """Tracks restarted: after a loss timeout, or by reconfiguration."""
        return self.resets + sum(track.resets for track in self._tracks)

    @property
    def rejected_count(self) -> int:
        """Measurements gated out since the last reconfiguration."""
        return sum(track.rejected for track in self._tracks)

    @property
    def manoeuvre_probability(self) -> float | None:
        """The IMM's probability of its manoeuvre and velocity-jump models (all but the smooth one), mean over
        the started tracks (None for the other estimators, or before a measurement)."""
        values = [1.0 - track.mode_probabilities[0] for track in self._tracks
                  if isinstance(track, InteractingMultipleModel) and track.initialized]
        return float(np.mean(values)) if values else None

    def update(self, t: float, features: StereoFeatures, base_t_camera: np.ndarray, camera: PinholeCamera,
               baseline: float) -> FrameReport:
        """Fold in the matched features of the frame stamped ``t`` seen from camera pose ``base_t_camera`` through
        the rectified pair ``camera``, ``baseline``."""
        updates = []
        points = features.points @ base_t_camera[:3, :3].T + base_t_camera[:3, 3]
        measured = np.flatnonzero(features.valid & np.isfinite(points).all(axis=1) & (features.points[:, 2] > 0.0))
        covariances = [None] * self.count
        if self.settings.pixel_std > 0.0 and len(measured):
            rotation = base_t_camera[:3, :3]
            in_camera = rectified_point_covariance(features.points[measured], camera, baseline,
                                                   self.settings.pixel_std)
            for index, covariance in zip(measured, rotation @ in_camera @ rotation.T):
                covariances[index] = covariance[:2, :2]
        for index in measured:
            track = self._tracks[index]
            if track.last_time is not None and t <= track.last_time:
                continue
            updates.append(track.update(t, points[index, :2], covariances[index]))
            height = self._heights[index]
            self._heights[index] = points[index, 2] if not np.isfinite(height) else \
                height + HEIGHT_SMOOTHING * (points[index, 2] - height)
        return FrameReport(tuple(updates))

    def predict(self, t: float, base_t_camera: np.ndarray, camera: PinholeCamera, baseline: float,
                measured: StereoFeatures) -> TargetPrediction:
        """Features at ``t`` seen from ``base_t_camera``; untracked ones are passed through from ``measured``
        with zero velocity. The ``none`` estimator passes everything through (no prediction)."""
        predicted = StereoFeatures(measured.ids.copy(), measured.valid.copy(), measured.left.copy(),
                                   measured.right.copy(), measured.points.copy())
        velocity_left, velocity_right = np.zeros((self.count, 2)), np.zeros((self.count, 2))
        sigma = np.full(self.count, np.nan)
        tracked = np.zeros(self.count, dtype=bool)
        if self.estimator == "none":
            return TargetPrediction(predicted, velocity_left, velocity_right, sigma, measured.valid.copy())
        camera_t_base = invert_transform(base_t_camera)
        for index, track in enumerate(self._tracks):
            if not track.initialized or t - track.last_accepted > self.settings.loss_timeout:
                continue
            position, velocity = track.predict(t)
            point = camera_t_base[:3, :3] @ np.array([*position, self._heights[index]]) + camera_t_base[:3, 3]
            point_velocity = camera_t_base[:3, :3] @ np.array([*velocity, 0.0])
            x, y, z = point
            if z <= 1e-3:
                continue
            dx, dy, dz = point_velocity
            predicted.points[index] = point
            predicted.left[index] = camera.fx * x / z + camera.cx, camera.fy * y / z + camera.cy
            predicted.right[index] = camera.fx * (x - baseline) / z + camera.cx, predicted.left[index, 1]
            velocity_left[index] = (camera.fx * (dx * z - x * dz) / z ** 2, camera.fy * (dy * z - y * dz) / z ** 2)
            velocity_right[index] = camera.fx * (dx * z - (x - baseline) * dz) / z ** 2, velocity_left[index, 1]
            sigma[index] = track.position_std()
            tracked[index] = True
        return TargetPrediction(predicted, velocity_left, velocity_right, sigma, tracked)
