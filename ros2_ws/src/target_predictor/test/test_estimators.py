"""Estimators on synthetic table-plane trajectories: prediction error, turning motion, gaps, outliers."""

import numpy as np
import pytest

from finite_difference import central_difference_jacobian
from ibvs_core.errors import IbvsInputError
from target_predictor.estimators import ctrv_jacobian, ctrv_step, make_estimator

PERIOD = 1.0 / 30.0
LOOK_AHEAD = 0.1


def linear(t):
    return np.array([0.25 + 0.03 * t, 0.2 + 0.01 * t])


def circular(t, radius=0.04, speed=0.03):
    angle = speed * t / radius
    return np.array([0.27 + radius * np.cos(angle), 0.22 + radius * np.sin(angle)])


def figure_eight(t, radius=0.04, omega=0.6):
    return np.array([0.27 + radius * np.sin(omega * t), 0.22 + 0.5 * radius * np.sin(2 * omega * t)])


def prediction_rms(name, path, noise=0.0005, drop=0.0, seconds=12.0, seed=0):
    """RMS error of the position predicted LOOK_AHEAD ahead, after a 2 s warm-up."""
    rng = np.random.default_rng(seed)
    estimator = make_estimator(name)
    errors = []
    for k in range(int(seconds / PERIOD)):
        t = k * PERIOD
        if k > 0 and rng.random() < drop:
            continue
        estimator.update(t, path(t) + rng.normal(0.0, noise, 2))
        if t > 2.0:
            predicted, _ = estimator.predict(t + LOOK_AHEAD)
            errors.append(np.linalg.norm(predicted - path(t + LOOK_AHEAD)))
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.parametrize("path", [linear, circular, figure_eight], ids=["linear", "circular", "figure_eight"])
@pytest.mark.parametrize("drop", [0.0, 0.2])
def test_every_estimator_predicts_better_than_none(path, drop):
    baseline = prediction_rms("none", path, drop=drop)
    for name, factor in (("kf", 0.5), ("ekf", 0.5), ("rls", 0.8), ("ca", 0.5), ("imm", 0.5)):
        assert prediction_rms(name, path, drop=drop) < factor * baseline, name


def test_ekf_beats_kf_on_turning_motion():
    tight = lambda t: circular(t, radius=0.02, speed=0.04)
    assert prediction_rms("ekf", tight) < prediction_rms("kf", tight)


def test_ca_follows_a_speed_change_that_kf_lags_and_predicts_with_its_acceleration():
    accelerating = lambda t: np.array([0.25 + 0.005 * t + 0.004 * t ** 2, 0.2 + 0.002 * t ** 2])
    assert prediction_rms("ca", accelerating) < 0.85 * prediction_rms("kf", accelerating)
    for path in (circular, figure_eight):
        assert prediction_rms("ca", path) < 0.85 * prediction_rms("kf", path)
    estimator = make_estimator("ca")
    for k in range(300):
        estimator.update(k * PERIOD, accelerating(k * PERIOD))
    t = 299 * PERIOD
    position, velocity = estimator.predict(t + 0.1)
    np.testing.assert_allclose(velocity, [0.005 + 0.008 * (t + 0.1), 0.004 * (t + 0.1)], atol=2e-4)
    np.testing.assert_allclose(position, accelerating(t + 0.1), atol=2e-4)


def velocity_rms(name, path, speed_of, noise=0.00015, seconds=20.0, seed=0):
    """RMS error (m/s) of the estimated velocity after a 3 s warm-up (what the servo feeds forward)."""
    rng = np.random.default_rng(seed)
    estimator = make_estimator(name)
    errors = []
    for k in range(int(seconds / PERIOD)):
        t = k * PERIOD
        estimator.update(t, path(t) + rng.normal(0.0, noise, 2))
        if t > 3.0:
            errors.append(np.linalg.norm(estimator.predict(t)[1] - speed_of(t)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_imm_follows_a_brisk_figure_eight_that_ca_lags_and_stays_as_smooth_on_a_slow_circle():
    omega = 0.04 / (0.04 * 0.9704)  # figure_eight_fast_verged.yaml: mean 4 cm/s, up to 8.5 cm/s^2
    brisk = lambda t: figure_eight(t, omega=omega)
    brisk_velocity = lambda t: np.array([0.04 * omega * np.cos(omega * t), 0.04 * omega * np.cos(2 * omega * t)])
    slow = lambda t: circular(t, radius=0.03, speed=0.02)
    slow_velocity = lambda t: 0.02 * np.array([-np.sin(0.02 * t / 0.03), np.cos(0.02 * t / 0.03)])
    assert velocity_rms("imm", brisk, brisk_velocity) < 0.5 * velocity_rms("ca", brisk, brisk_velocity)
    assert velocity_rms("imm", slow, slow_velocity) < 1.1 * velocity_rms("ca", slow, slow_velocity)
    estimator = make_estimator("imm")
    for k in range(90):
        estimator.update(k * PERIOD, slow(k * PERIOD))
    steady = estimator.mode_probabilities
    for k in range(90, 100):
        estimator.update(k * PERIOD, slow(k * PERIOD) + np.array([0.0005 * (k - 89) ** 2, 0.0]))
    assert steady.sum() == pytest.approx(1.0) and steady[0] > 0.5
    assert estimator.mode_probabilities[1] > steady[1], "a sudden acceleration shifts weight to the manoeuvre model"


def test_velocity_estimates_on_a_line():
    for name in ("kf", "ekf", "rls", "ca", "imm"):
        estimator = make_estimator(name)
        for k in range(200):
            estimator.update(k * PERIOD, linear(k * PERIOD))
        _, velocity = estimator.predict(200 * PERIOD)
        np.testing.assert_allclose(velocity, [0.03, 0.01], atol=2e-3, err_msg=name)


@pytest.mark.parametrize("state", [np.array([0.2, 0.1, 0.7, 0.05, 0.8]), np.array([0.2, 0.1, -2.0, 0.03, 1e-8])])
def test_ctrv_jacobian_matches_finite_differences(state):
    numeric = central_difference_jacobian(lambda s: ctrv_step(s, 0.05), state, step=1e-7)
    np.testing.assert_allclose(ctrv_jacobian(state, 0.05), numeric, atol=1e-6)


@pytest.mark.parametrize("name", ["kf", "ekf", "rls", "ca", "imm"])
def test_outliers_are_gated_and_loss_resets(name):
    estimator = make_estimator(name)
    for k in range(60):
        estimator.update(k * PERIOD, linear(k * PERIOD))
    update = estimator.update(60 * PERIOD, linear(60 * PERIOD) + np.array([0.05, 0.0]))
    assert not update.accepted and estimator.rejected == 1
    predicted, _ = estimator.predict(61 * PERIOD)
    assert np.linalg.norm(predicted - linear(61 * PERIOD)) < 0.002
    resets = estimator.resets
    estimator.update(60 * PERIOD + 2.0, np.array([0.3, 0.3]))
    assert estimator.resets == resets + 1
    np.testing.assert_allclose(estimator.predict(60 * PERIOD + 2.0)[0], [0.3, 0.3])


@pytest.mark.parametrize("name", ["kf", "ekf", "rls", "ca", "imm"])
def test_a_reversal_restarts_the_track_after_max_rejections(name):
    estimator = make_estimator(name)
    for k in range(60):
        estimator.update(k * PERIOD, linear(k * PERIOD))
    moved = linear(60 * PERIOD) + np.array([0.05, 0.0])
    for k in range(60, 63):
        estimator.update(k * PERIOD, moved + 0.0001 * (k - 60))
    assert estimator.resets == 1 and estimator.consecutive_rejections == 0
    np.testing.assert_allclose(estimator.predict(62 * PERIOD)[0], moved + 0.0002, atol=1e-9)


def test_bad_input_is_refused():
    estimator = make_estimator("kf")
    with pytest.raises(IbvsInputError):
        estimator.predict(0.0)
    estimator.update(1.0, np.array([0.1, 0.1]))
    with pytest.raises(IbvsInputError):
        estimator.update(0.5, np.array([0.1, 0.1]))
    with pytest.raises(IbvsInputError):
        estimator.update(2.0, np.array([np.nan, 0.1]))
    with pytest.raises(IbvsInputError):
        make_estimator("particle")
