"""Estimators on synthetic table-plane trajectories: prediction error, turning motion, gaps, outliers."""

import numpy as np
import pytest
from scipy.linalg import expm

from finite_difference import central_difference_jacobian
from ibvs_core.errors import IbvsInputError
from target_predictor.estimators import EstimatorSettings, ctrv_jacobian, ctrv_step, make_estimator, ornstein_uhlenbeck_velocity

PERIOD = 1.0 / 30.0
LOOK_AHEAD = 0.1
KEEPS_ITS_VELOCITY = EstimatorSettings(velocity_correlation_time=2.0, velocity_std=0.03)  # OU on a line's motion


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


def test_imm_follows_a_brisk_figure_eight_that_ca_lags_and_stays_nearly_as_smooth_on_a_slow_circle():
    omega = 0.04 / (0.04 * 0.9704)  # figure_eight_fast_verged.yaml: mean 4 cm/s, up to 8.5 cm/s^2
    brisk = lambda t: figure_eight(t, omega=omega)
    brisk_velocity = lambda t: np.array([0.04 * omega * np.cos(omega * t), 0.04 * omega * np.cos(2 * omega * t)])
    slow = lambda t: circular(t, radius=0.03, speed=0.02)
    slow_velocity = lambda t: 0.02 * np.array([-np.sin(0.02 * t / 0.03), np.cos(0.02 * t / 0.03)])
    assert velocity_rms("imm", brisk, brisk_velocity) < 0.5 * velocity_rms("ca", brisk, brisk_velocity)
    # the models that follow a reversal (test below) cost some smoothness: 1.05 against 0.84 mm/s
    assert velocity_rms("imm", slow, slow_velocity) < 1.3 * velocity_rms("ca", slow, slow_velocity)
    estimator = make_estimator("imm")
    for k in range(90):
        estimator.update(k * PERIOD, slow(k * PERIOD))
    steady = estimator.mode_probabilities
    for k in range(90, 100):
        estimator.update(k * PERIOD, slow(k * PERIOD) + np.array([0.0005 * (k - 89) ** 2, 0.0]))
    assert steady.sum() == pytest.approx(1.0) and steady[0] > 0.5
    assert estimator.mode_probabilities[0] < steady[0], "a sudden acceleration shifts weight off the smooth model"


def reversal_rms(name, settings=None, horizon=0.05, noise=0.00015, seeds=5):
    """Mean over seeds of the RMS error of the position predicted ``horizon`` ahead from 0.5 s before to 0.6 s
    after a line's instant reversal at 2 cm/s (the shipped ``linear`` scenario's manoeuvre)."""
    def reversing(t):
        return np.array([0.25 + 0.02 * (t if t < 2.0 else 4.0 - t), 0.2])
    values = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        estimator = make_estimator(name, settings)
        errors = []
        for k in range(int(2.6 / PERIOD)):
            t = k * PERIOD
            estimator.update(t, reversing(t) + rng.normal(0.0, noise, 2))
            if t > 1.5:
                errors.append(np.linalg.norm(estimator.predict(t + horizon)[0] - reversing(t + horizon)))
        values.append(np.sqrt(np.mean(np.square(errors))))
    return float(np.mean(values))


def test_imm_follows_a_reversal_that_ca_and_the_imm_without_its_jump_model_lag():
    imm = reversal_rms("imm")
    assert imm < 0.6 * reversal_rms("ca")
    assert imm < 0.85 * reversal_rms("imm", EstimatorSettings(jump_acceleration_std=1e-4))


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


@pytest.mark.parametrize("dt, tau", [(1.0 / 30.0, 0.06), (0.3, 0.06), (0.01, 2.0), (0.2, 0.02)])
def test_ornstein_uhlenbeck_transition_is_the_exact_discretization(dt, tau):
    """Van Loan's method: expm of [[-A, G G^T], [0, A^T]] dt gives F and Q of dx = A x dt + G dW."""
    variance = 0.008 ** 2
    a = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
    g = np.array([[0.0], [np.sqrt(2.0 * variance / tau)]])
    block = expm(np.block([[-a, g @ g.T], [np.zeros((2, 2)), a.T]]) * dt)
    f_axis = block[2:, 2:].T
    q_axis = f_axis @ block[:2, 2:]
    f, q = ornstein_uhlenbeck_velocity(dt, tau, variance)
    for offset in (0, 1):
        index = np.array([offset, offset + 2])
        np.testing.assert_allclose(f[np.ix_(index, index)], f_axis, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(q[np.ix_(index, index)], q_axis, rtol=1e-6, atol=1e-16)
    assert not f[0, 1] and not f[0, 3] and not q[0, 1] and not q[0, 3], "the axes are independent"


@pytest.mark.parametrize("tau", [1e2, 1e4, 1e6])
def test_a_long_velocity_memory_is_the_constant_velocity_model(tau):
    """OU with ``2 sigma^2 / tau = q^2`` held: as ``tau`` grows, continuous white-noise acceleration ``q^2``."""
    dt, acceleration_variance = 1.0 / 30.0, 0.05 ** 2
    f, q = ornstein_uhlenbeck_velocity(dt, tau, acceleration_variance * tau / 2.0)
    axis = acceleration_variance * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0], [dt ** 2 / 2.0, dt]])
    np.testing.assert_allclose(f, np.eye(4) + np.eye(4, k=2) * dt, atol=2.0 * dt / tau)
    np.testing.assert_allclose(q[np.ix_([0, 2], [0, 2])], axis, rtol=dt / tau * 2)
    np.testing.assert_allclose(q[np.ix_([1, 3], [1, 3])], axis, rtol=dt / tau * 2)


def wandering(seconds, seed, speed=0.015, period=1.0 / 240.0):
    """A part wandering as random_walk.yaml's does: a velocity that forgets itself in ~0.06 s, at most ``speed``."""
    rng = np.random.default_rng(seed)
    position, velocity, path = np.array([0.25, 0.2]), np.zeros(2), []
    for _ in range(int(seconds / period)):
        velocity = 0.98 * velocity + 0.2 * speed * rng.normal(size=2)
        velocity *= min(1.0, speed / np.linalg.norm(velocity))
        position = position + velocity * period
        path.append(position)
    return lambda t: path[min(int(t / period), len(path) - 1)]


@pytest.mark.parametrize("horizon", [0.2, 0.3])
def test_ou_predicts_a_wandering_part_that_the_velocity_models_overshoot(horizon):
    """The blind descent of a pick: a constant-velocity or turn-rate model carries the last velocity on long
    after the part has forgotten it; the OU model's prediction stops within ``tau v``."""
    errors = {name: [] for name in ("kf", "ekf", "ou")}
    for seed in range(3):
        path = wandering(10.0, seed)
        rng = np.random.default_rng(50 + seed)
        estimators = {name: make_estimator(name) for name in errors}
        for k in range(int(9.0 / PERIOD)):
            t = k * PERIOD
            z = path(t) + rng.normal(0.0, 0.0005, 2)
            for name, estimator in estimators.items():
                estimator.update(t, z)
                if t > 2.0:
                    errors[name].append(np.linalg.norm(estimator.predict(t + horizon)[0] - path(t + horizon)))
    rms = {name: float(np.sqrt(np.mean(np.square(e)))) for name, e in errors.items()}
    assert rms["ou"] < 0.85 * min(rms["kf"], rms["ekf"]), rms


def test_ou_settings_change_its_memory():
    slow = make_estimator("ou", EstimatorSettings(velocity_correlation_time=5.0, velocity_std=0.05))
    quick = make_estimator("ou")
    for estimator in (slow, quick):
        for k in range(60):
            estimator.update(k * PERIOD, linear(k * PERIOD))
    t = 59 * PERIOD
    np.testing.assert_allclose(slow.predict(t + 0.3)[0], linear(t + 0.3), atol=1e-3)
    travelled = np.linalg.norm(quick.predict(t + 0.3)[0] - quick.predict(t)[0])
    assert travelled < 0.06 * np.linalg.norm([0.03, 0.01]) + 1e-4, "at most tau v ahead"


@pytest.mark.parametrize("name", ["kf", "ekf", "rls", "ca", "imm", "ou"])
def test_outliers_are_gated_and_loss_resets(name):
    estimator = make_estimator(name, KEEPS_ITS_VELOCITY)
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


@pytest.mark.parametrize("name", ["none", "kf", "ekf", "rls", "ca", "imm", "ou"])
def test_a_measurement_covariance_stands_for_measurement_std(name):
    told = make_estimator(name, KEEPS_ITS_VELOCITY)
    given = make_estimator(name, EstimatorSettings(velocity_correlation_time=2.0, velocity_std=0.03,
                                                   measurement_std=0.05))
    covariance = np.eye(2) * KEEPS_ITS_VELOCITY.measurement_std ** 2
    rng = np.random.default_rng(4)
    for k in range(40):
        z = linear(k * PERIOD) + rng.normal(0.0, 0.0005, 2) + (k == 30) * np.array([0.01, 0.0])
        assert told.update(k * PERIOD, z).accepted == given.update(k * PERIOD, z, covariance).accepted
        np.testing.assert_allclose(given.position_std(), told.position_std(), rtol=1e-9)
    np.testing.assert_allclose(given.predict(45 * PERIOD), told.predict(45 * PERIOD), rtol=1e-9, atol=1e-12)
    assert given.rejected == told.rejected == (name != "none")


@pytest.mark.parametrize("name", ["kf", "ekf", "rls", "ca", "imm", "ou"])
def test_a_reversal_restarts_the_track_after_max_rejections(name):
    estimator = make_estimator(name, KEEPS_ITS_VELOCITY)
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
