"""Convergence and tracking figures: the definitions of the Table 1 report on known series."""
import json

import numpy as np
import pytest

from ibvs_experiments.trial_metrics import (
    ground_truth_figures,
    json_ready,
    measured_point_errors,
    overshoot_fraction,
    proportional_lag_px,
    series_errors,
    settling_time,
    tracking_figures,
)


def test_static_convergence_is_the_last_entry_below_the_threshold():
    t = np.arange(0.0, 10.0, 1 / 30)
    error = 80.0 * np.exp(-0.8 * t) + 0.2
    figures = tracking_figures(t, error, 0.7 * error, converge_px=1.5)
    expected = np.log(80.0 / 1.3) / 0.8
    assert abs(figures.convergence_time_s - expected) < 1 / 30 + 1e-9
    assert figures.band_px == 1.5
    assert figures.tracking_max_px <= 1.5


def test_a_lagging_servo_converges_to_its_lag_band_and_reports_the_lag_as_tracking_error():
    t = np.arange(0.0, 15.0, 1 / 30)
    lag = 28.0
    error = lag + 60.0 * np.exp(-0.8 * t)
    figures = tracking_figures(t, error, error, converge_px=1.5)
    assert abs(figures.band_px - 1.2 * lag) < 0.1
    assert 2.0 < figures.convergence_time_s < 4.0
    assert abs(figures.tracking_rms_px - lag) < 2.0


def test_convergence_needs_the_hold_time_in_the_band_and_ignores_a_later_single_spike():
    t = np.arange(0.0, 10.0, 0.1)
    error = np.where(t < 2.0, 10.0, 1.0)
    error[np.isclose(t, 2.3)] = 2.0
    error[np.isclose(t, 8.0)] = 1.7
    figures = tracking_figures(t, error, error, converge_px=1.5)
    assert abs(figures.convergence_time_s - 2.4) < 1e-9, "2.0 is cut by the spike at 2.3; 8.0 is long after"
    assert figures.tracking_max_px == 1.7
    error = np.where(t < 9.7, 10.0, 1.0)
    assert tracking_figures(t, error, error, converge_px=1.5).convergence_time_s is None, "too late to hold"
    figures = tracking_figures(t, np.linspace(50.0, 100.0, t.size), np.ones(t.size), converge_px=1.0)
    assert figures.convergence_time_s is None and figures.tracking_rms_px is None, "a growing error never converges"


def test_settling_time_needs_the_hold_below_the_threshold_and_overshoot_is_measured_past_the_goal():
    t = np.arange(0.0, 3.0, 1.0 / 30.0)
    error = 40.0 * np.exp(-3.0 * t)
    error[45] = 2.0
    settled = settling_time(t, error, 1.0)
    assert settled is not None and 1.5 < settled < 1.6
    assert settling_time(t, error + 1.5, 1.0) is None
    vectors = np.outer(np.exp(-3.0 * t) * np.cos(5.0 * t), [3.0, 4.0])
    expected = -np.min(np.exp(-3.0 * t) * np.cos(5.0 * t))
    assert overshoot_fraction(vectors) == pytest.approx(expected)
    assert overshoot_fraction(np.outer(np.exp(-t), [1.0, 2.0])) == 0.0


def test_proportional_lag_and_strict_json():
    assert abs(proportional_lag_px(622.0, 0.02, 0.25, 0.8) - 62.2) < 1e-9
    text = json.dumps(json_ready({"a": float("nan"), "b": [np.float64(1.5), np.int64(2), float("inf")]}),
                      allow_nan=False)
    assert json.loads(text) == {"a": None, "b": [1.5, 2, None]}


def test_ground_truth_figures_split_the_measured_error_into_true_tracking_and_measurement_error():
    """True features 0.3 px off the set-point along u, measured ones jittering +-0.4 px along v around them with
    a 0.1 px bias along u: the true RMS is 0.3, the measurement error's RMS and bias come out per coordinate,
    frames before convergence and frames with a missing feature are left out."""
    setpoint = np.array([[100.0, 100.0], [140.0, 100.0]])
    times = np.arange(0.0, 4.0, 1 / 30)
    true = np.tile(np.hstack([setpoint + [0.3, 0.0], setpoint + [0.3, 0.0]]), (len(times), 1, 1))
    true[times < 1.0] += 20.0
    jitter = np.where(np.arange(len(times)) % 2 == 0, 0.4, -0.4)[:, None, None]
    measured = true.copy()
    measured[:, :, [0, 2]] += 0.1
    measured[:, :, [1, 3]] += jitter
    measured[-1, 0, 0] = np.nan
    figures = ground_truth_figures(times, true, measured, setpoint, setpoint, "stereo", 1.0)
    assert figures["tracking_rms_true_px"] == pytest.approx(0.3)
    assert figures["measurement_error_rms_px"] == pytest.approx(np.sqrt((0.1 ** 2 + 0.4 ** 2) / 2), rel=1e-3)
    assert figures["measurement_bias_px"] == pytest.approx(np.sqrt(0.1 ** 2 / 2), abs=0.01)
    assert ground_truth_figures(times, true, measured, setpoint, setpoint, "stereo", None)["tracking_rms_true_px"] is None


def test_record_topics_expand_default_and_the_recorder_is_stopped_last():
    from ibvs_bringup.launcher import Profile, record_topics, with_recorder
    from ibvs_tools.recorder import DEFAULT_TOPICS

    topics = record_topics("default,/stereo/left/image_rect, joint_states")
    assert topics[:len(DEFAULT_TOPICS)] == DEFAULT_TOPICS and topics[-1] == "/stereo/left/image_rect"
    assert len(topics) == len(set(topics))
    profile = with_recorder(Profile("p", "d", True), ["/a", "/b"], "x.mcap")
    recorder = profile.nodes[-1]
    assert recorder.executable == "ibvs_record" and recorder.stop_rank == 3
    assert "topics:=['/a', '/b']" in recorder.arguments


def test_point_errors_are_the_measured_features_and_frames_missing_one_are_left_out():
    goal_left, goal_right = np.array([[10.0, 10.0], [20.0, 10.0]]), np.array([[5.0, 10.0], [15.0, 10.0]])
    frame = np.array([[13.0, 14.0, 5.0, 10.0], [20.0, 10.0, 15.0, 11.0]])
    missing = frame.copy()
    missing[1, 2:] = np.nan
    max_error, mean_error = measured_point_errors([frame, missing], goal_left, goal_right, "stereo")
    assert max_error[0] == pytest.approx(5.0) and mean_error[0] == pytest.approx(6.0 / 4.0)
    assert np.isnan(max_error[1]) and np.isnan(mean_error[1])
    mono_max, _ = measured_point_errors([missing], goal_left, goal_right, "mono")
    assert mono_max[0] == pytest.approx(5.0), "mono judges the left image only"
    series = {"t": [0.0, 0.1], "feature_pixels": [frame.tolist(), missing.tolist()],
              "max_point_error_px": [0.0, 0.0], "mean_point_error_px": [0.0, 0.0]}
    times, max_errors, _ = series_errors(series, goal_left, goal_right, "stereo")
    assert times.tolist() == [0.0] and max_errors.tolist() == [5.0], "the servo's own (predicted) errors are not used"
    old = {"t": [0.0], "max_point_error_px": [2.0], "mean_point_error_px": [1.0]}
    assert series_errors(old, goal_left, goal_right, "stereo")[1].tolist() == [2.0]


def test_the_fault_suite_judges_the_last_measured_error_of_the_trials_last_half_second():
    from ibvs_experiments.fault_suite import final_error

    t = [9.0, 9.6, 9.8, 9.9, 10.0]
    assert final_error({"t": t, "max_point_error_px": [5.0, 3.0, 0.4, None, None]}) == 0.4
    assert final_error({"t": t, "max_point_error_px": [0.4, None, None, None, float("nan")]}) is None
    assert final_error({"t": t, "max_point_error_px": [0.4, 0.3, 0.2, 0.1, 2.5]}) == 2.5
    assert final_error({}) is None
