"""The joint-space law (Eq. 30-34): pseudo-inverse, condition number, velocity and position limits."""
import numpy as np
import pytest

from ibvs_controller.control_law import ControlLawError, IbvsControlLaw, condition_number, damped_pseudo_inverse
from scara_description.kinematics import JointLimits, ScaraKinematics

KIN = ScaraKinematics()
LIMITS = JointLimits.from_kinematics(KIN)
RNG = np.random.default_rng(5)
PERIOD = 1.0 / 30.0
Q_MID = 0.5 * (KIN.lower + KIN.upper)


def test_pseudo_inverse_matches_moore_penrose_and_damps():
    matrix = RNG.normal(size=(16, 4)) * 100.0
    np.testing.assert_allclose(damped_pseudo_inverse(matrix), np.linalg.pinv(matrix), rtol=1e-9, atol=1e-12)
    damped = damped_pseudo_inverse(matrix, damping=50.0)
    assert np.linalg.norm(damped, 2) < np.linalg.norm(np.linalg.pinv(matrix), 2)


def test_pseudo_inverse_drops_null_directions():
    matrix = np.outer(RNG.normal(size=8), RNG.normal(size=4))
    inverse = damped_pseudo_inverse(matrix)
    np.testing.assert_allclose(matrix @ inverse @ matrix, matrix, atol=1e-9)
    assert np.isfinite(inverse).all()


def test_condition_number_is_ratio_of_singular_values():
    matrix = RNG.normal(size=(8, 4))
    assert condition_number(matrix) == pytest.approx(np.linalg.cond(matrix))
    assert condition_number(np.zeros((8, 4))) == float("inf")


def test_unconstrained_step_is_minus_gain_pinv_error():
    law = IbvsControlLaw(LIMITS, gain=0.8)
    jacobian = RNG.normal(size=(8, 4)) * 1e3
    error = RNG.normal(size=8)
    command = law.joint_velocity(jacobian, error, Q_MID, PERIOD)
    np.testing.assert_allclose(command.velocity, -0.8 * np.linalg.pinv(jacobian) @ error, rtol=1e-9)
    assert command.limited_by == "none"
    assert command.error_norm == pytest.approx(np.linalg.norm(error))


def test_target_velocity_and_integral_terms_are_compensated():
    law = IbvsControlLaw(LIMITS, gain=0.5)
    jacobian = RNG.normal(size=(8, 4)) * 1e3
    error, target, integral = RNG.normal(size=(3, 8))
    command = law.joint_velocity(jacobian, error, Q_MID, PERIOD, target_feature_velocity=target,
                                 integral_term=integral)
    expected = np.linalg.pinv(jacobian) @ (-0.5 * error - target - integral)
    np.testing.assert_allclose(command.velocity, expected, rtol=1e-9)


def test_velocity_limit_scales_the_whole_vector():
    law = IbvsControlLaw(LIMITS, gain=1.0)
    jacobian = np.eye(8, 4)
    error = np.array([-30.0, 1.0, 0.001, -0.5, 0.0, 0.0, 0.0, 0.0])
    unconstrained = -np.linalg.pinv(jacobian) @ error
    command = law.joint_velocity(jacobian, error, Q_MID, PERIOD)
    assert np.max(np.abs(command.velocity) / LIMITS.velocity) == pytest.approx(1.0)
    np.testing.assert_allclose(command.velocity / np.linalg.norm(command.velocity),
                               unconstrained / np.linalg.norm(unconstrained))
    assert command.limited_by == "velocity" and command.velocity_scale < 1.0


def test_joint_at_a_limit_only_moves_back_and_the_others_take_over():
    law = IbvsControlLaw(LIMITS, gain=1.0)
    jacobian = RNG.normal(size=(8, 4))
    q = np.array([KIN.upper[0], 0.3, 0.05, 0.0])
    wanted = np.array([0.05, 0.02, -0.01, 0.03])
    error = -jacobian @ wanted
    command = law.joint_velocity(jacobian, error, q, PERIOD)
    assert command.velocity[0] <= 0.0
    assert "shoulder_joint" in command.position_limited
    unheld = np.linalg.pinv(jacobian[:, 1:]) @ (-error - jacobian[:, 0] * command.velocity[0])
    np.testing.assert_allclose(command.velocity[1:], unheld, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_no_command_crosses_a_position_limit_within_one_period(seed):
    rng = np.random.default_rng(seed)
    law = IbvsControlLaw(LIMITS, gain=2.0)
    q = np.clip(rng.uniform(KIN.lower, KIN.upper) + rng.choice([-1, 1], 4) * 0.5, KIN.lower, KIN.upper)
    command = law.joint_velocity(rng.normal(size=(16, 4)), rng.normal(size=16) * 500.0, q, PERIOD)
    after = q + command.velocity * PERIOD
    assert np.all(after >= KIN.lower - 1e-12) and np.all(after <= KIN.upper + 1e-12)
    assert np.all(np.abs(command.velocity) <= LIMITS.velocity * (1 + 1e-12))


def test_a_joint_already_past_a_limit_is_not_driven_further():
    law = IbvsControlLaw(LIMITS)
    q = np.array([KIN.upper[0] + 0.01, 0.0, 0.05, 0.0])
    jacobian = np.eye(8, 4)
    error = np.array([-1.0, 0, 0, 0, 0, 0, 0, 0])
    assert law.joint_velocity(jacobian, error, q, PERIOD).velocity[0] == 0.0


@pytest.mark.parametrize("kwargs", [
    {"jacobian": np.full((8, 4), np.nan)},
    {"error": np.array([np.nan] * 8)},
    {"error": np.zeros(6)},
    {"jacobian": np.zeros((8, 3))},
    {"q": np.array([0.0, np.inf, 0.0, 0.0])},
    {"period": 0.0},
    {"target_feature_velocity": np.zeros(4)},
])
def test_bad_inputs_raise_control_law_error(kwargs):
    arguments = {"jacobian": np.eye(8, 4), "error": np.ones(8), "q": np.zeros(4), "period": PERIOD} | kwargs
    with pytest.raises(ControlLawError):
        IbvsControlLaw(LIMITS).joint_velocity(**arguments)


def test_bad_gain_is_refused():
    with pytest.raises(ControlLawError):
        IbvsControlLaw(LIMITS, gain=0.0)


def test_the_integral_term_removes_the_lag_of_a_constant_target_velocity():
    from ibvs_controller.control_law import ErrorIntegral

    def steady_error(integral, gain=0.8, drift=(20.0, -10.0), period=1 / 30, seconds=30.0):
        drift = np.array(drift)
        error = np.zeros(2)
        for _ in range(int(seconds / period)):
            term = integral.term(2)
            error_rate = -gain * error - (0.0 if term is None else term) + drift
            integral.add(error, period, limited=False)
            error = error + error_rate * period
        return error

    np.testing.assert_allclose(steady_error(ErrorIntegral(0.0, 60.0)), [25.0, -12.5], rtol=1e-3)
    assert np.abs(steady_error(ErrorIntegral(0.5, 60.0))).max() < 0.05


def test_the_integral_term_does_not_wind_up():
    from ibvs_controller.control_law import ErrorIntegral

    integral = ErrorIntegral(2.0, 5.0)
    assert integral.term(2) is None
    for _ in range(100):
        integral.add(np.array([100.0, -100.0]), 0.1, limited=False)
    np.testing.assert_allclose(integral.term(2), [5.0, -5.0])
    integral.add(np.array([-1.0, 1.0]), 0.1, limited=False)
    assert integral.term(2)[0] < 5.0, "the clamped sum comes back at once"
    before = integral.term(2).copy()
    integral.add(np.array([100.0, 100.0]), 0.1, limited=True)
    np.testing.assert_allclose(integral.term(2), before)
    assert integral.term(3) is None
    integral.reset()
    assert integral.term(2) is None
    with pytest.raises(ControlLawError):
        ErrorIntegral(-1.0, 5.0)
