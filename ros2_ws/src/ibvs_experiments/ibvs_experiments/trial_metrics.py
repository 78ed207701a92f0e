"""Figures of a servo trial from its time series (sim time), defined once for the runner and the benchmark.

- Point error: a *measured* feature's pixel distance to its set-point in one image (the tracker's features,
  not the ones the servo acts on: with prediction those are predicted to the actuation time, and the servo
  drives *them* to the set-point, so their error is not the error the camera shows); per frame the *max* and
  the *mean* over the features (both images in stereo, the left in mono). Frames in which a feature was not
  measured are left out.
- Convergence time: the first time ``t_c`` from which the max point error stays at or below the band
  ``B = max(converge_px, 1.2 * p95 of the max point error over the final third of the trial)`` for
  ``hold_s`` (0.5 s). For a static part ``B = converge_px`` (the controller's own criterion); for a moving part it is the
  envelope of the steady tracking error, so a lagging servo still "converges" to its lag, as in the
  paper's Table 1. ``None`` if the error never stays in the band, or if a band above ``converge_px`` is
  not below half the initial max point error (the error did not come down: no convergence at all).
- Tracking error: RMS (over frames from ``t_c`` on) of the mean point error, and the max of the max
  point error over the same frames.
- Tracking error from ground truth: the same RMS of the mean point error, over the same frames, of the *true*
  features (the part's feature points projected from the part's and the cameras' true poses through the
  ideal cameras), and the RMS per image coordinate of the measurement error (measured - true): the
  measured tracking error is the true one plus what the renderer's sampling, the image noise and the
  tracker add.
- Settling time (the fast-servo benchmark's convergence): the first time from which the max point error
  stays at or below a fixed threshold for ``hold_s``. Overshoot: how far the feature error vector goes
  past the goal, ``max_t max(0, -e(t) . e(0) / |e(0)|) / |e(0)|``.
- Proportional lag: the steady error of ``q_dot = -lambda J^+ e`` on a part moving at ``v`` on a plane at
  depth ``Z``: each point lags by ``f v / (Z lambda)`` pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINAL_FRACTION = 1.0 / 3.0
BAND_MARGIN = 1.2
HOLD_S = 0.5


@dataclass(frozen=True)
class TrackingFigures:
    """Convergence and tracking of one trial (times in s from the start of servoing, errors in px)."""

    convergence_time_s: float | None
    band_px: float
    tracking_rms_px: float | None
    tracking_max_px: float | None
    final_mean_point_error_px: float | None

    def as_dict(self) -> dict:
        """JSON-ready figures."""
        return dict(self.__dict__)


def measured_point_errors(pixels: np.ndarray, setpoint_left: np.ndarray, setpoint_right: np.ndarray,
                          mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the max and the mean point error (px) of the measured features, ``pixels`` frames x features
    x 4 (u_l, v_l, u_r, v_r), against the set-point; NaN in a frame where a feature was not measured."""
    pixels = np.asarray(pixels, float).reshape(len(pixels), len(setpoint_left), 4)
    errors = np.linalg.norm(pixels[:, :, 0:2] - np.asarray(setpoint_left, float), axis=2)
    if mode != "mono":
        errors = np.hstack([errors, np.linalg.norm(pixels[:, :, 2:4] - np.asarray(setpoint_right, float), axis=2)])
    return errors.max(axis=1), errors.mean(axis=1)


def series_errors(series: dict, setpoint_left: np.ndarray | None, setpoint_right: np.ndarray | None,
                  mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, max, mean)`` point errors of a trial report's series, recomputed from its measured feature pixels
    (so that a report written before the metric used them is judged the same way; without pixels or a
    set-point, the series' own errors), with only complete frames kept."""
    times = np.asarray(series.get("t", []), float)
    pixels = series.get("feature_pixels")
    if pixels is None or len(pixels) != len(times) or setpoint_left is None:
        max_errors, mean_errors = (np.asarray(series.get(k, []), float) for k in ("max_point_error_px",
                                                                                    "mean_point_error_px"))
    else:
        max_errors, mean_errors = measured_point_errors(pixels, setpoint_left, setpoint_right, mode)
    return complete_frames(times, max_errors, mean_errors)


def complete_frames(times: np.ndarray, max_errors: np.ndarray,
                    mean_errors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frames in which every feature was measured (finite errors)."""
    times, max_errors, mean_errors = (np.asarray(a, float) for a in (times, max_errors, mean_errors))
    complete = np.isfinite(max_errors) & np.isfinite(mean_errors)
    return times[complete], max_errors[complete], mean_errors[complete]


def tracking_figures(times: np.ndarray, max_errors: np.ndarray, mean_errors: np.ndarray,
                     converge_px: float, hold_s: float = HOLD_S) -> TrackingFigures:
    """Convergence time and tracking error of the series (``times`` from the start of servoing)."""
    times, max_errors, mean_errors = (np.asarray(a, float) for a in (times, max_errors, mean_errors))
    if times.size < 3:
        return TrackingFigures(None, converge_px, None, None, None)
    tail = max_errors[times >= times[0] + (1.0 - FINAL_FRACTION) * (times[-1] - times[0])]
    band = max(converge_px, BAND_MARGIN * float(np.percentile(tail, 95)))
    first = _first_held(times, max_errors <= band, hold_s)
    if first >= times.size or (band > converge_px and band >= 0.5 * max_errors[0]):
        return TrackingFigures(None, band, None, None, float(mean_errors[-1]))
    after = slice(first, None)
    return TrackingFigures(convergence_time_s=float(times[first]), band_px=band,
                           tracking_rms_px=float(np.sqrt(np.mean(np.square(mean_errors[after])))),
                           tracking_max_px=float(max_errors[after].max()),
                           final_mean_point_error_px=float(mean_errors[-1]))


def _first_held(times: np.ndarray, inside: np.ndarray, hold_s: float) -> int:
    """Index of the first sample from which ``inside`` holds for ``hold_s`` (``times.size`` if none)."""
    return next((k for k in range(times.size) if times[k] + hold_s <= times[-1]
                 and inside[k:np.searchsorted(times, times[k] + hold_s, side="right")].all()), times.size)


def ground_truth_figures(times: np.ndarray, true_pixels: np.ndarray, pixels: np.ndarray, setpoint_left: np.ndarray,
                         setpoint_right: np.ndarray, mode: str, convergence_time_s: float | None) -> dict:
    """Tracking RMS of the true features and RMS and mean (bias) of the measurement error per image coordinate,
    over the frames from ``convergence_time_s`` on in which every feature was measured; both arrays frames x
    features x 4 (u_l, v_l, u_r, v_r). ``None`` figures without a convergence time or such frames."""
    none = {"tracking_rms_true_px": None, "measurement_error_rms_px": None, "measurement_bias_px": None}
    times = np.asarray(times, float)
    if convergence_time_s is None or not times.size:
        return none
    count = len(setpoint_left)
    true_pixels, pixels = (np.asarray(a, float).reshape(len(times), count, 4) for a in (true_pixels, pixels))
    columns = slice(0, 2) if mode == "mono" else slice(0, 4)
    errors = (pixels - true_pixels)[:, :, columns].reshape(len(times), -1)
    frames = (times >= convergence_time_s) & np.isfinite(errors).all(axis=1)
    if not frames.any():
        return none
    _, true_mean = measured_point_errors(true_pixels[frames], setpoint_left, setpoint_right, mode)
    return {"tracking_rms_true_px": float(np.sqrt(np.mean(np.square(true_mean)))),
            "measurement_error_rms_px": float(np.sqrt(np.mean(np.square(errors[frames])))),
            "measurement_bias_px": float(np.linalg.norm(errors[frames].mean(axis=0)) / np.sqrt(errors.shape[1]))}


def settling_time(times: np.ndarray, max_errors: np.ndarray, threshold_px: float, hold_s: float = HOLD_S) -> float | None:
    """First time from which the max point error stays at or below ``threshold_px`` for ``hold_s``."""
    times, max_errors = np.asarray(times, float), np.asarray(max_errors, float)
    first = _first_held(times, max_errors <= threshold_px, hold_s)
    return None if first >= times.size else float(times[first])


def overshoot_fraction(errors: np.ndarray) -> float:
    """How far the error vectors (frames x k) go past the goal along the initial error, as a fraction of it."""
    errors = np.asarray(errors, float)
    initial = errors[0]
    size = float(np.linalg.norm(initial))
    if size == 0.0:
        return 0.0
    return float(max(0.0, np.max(-(errors @ initial) / size)) / size)


def proportional_lag_px(focal_px: float, speed: float, depth: float, gain: float) -> float:
    """Steady lag ``f v / (Z lambda)`` (px) of proportional IBVS on a part moving at ``speed`` (m/s)."""
    return focal_px * speed / (depth * gain)


def json_ready(value):
    """``value`` with NaN and infinities replaced by None (strict JSON) and numpy scalars made Python."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
