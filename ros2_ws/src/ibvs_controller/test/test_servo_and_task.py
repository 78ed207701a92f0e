"""The servo step on matched features and set-point files."""
import numpy as np
import pytest

from ibvs_controller.kinematic_loop import ideal_features, table_square
from ibvs_controller.servo import ServoSettings, servo_step
from ibvs_controller.setpoint import SetPoint, SetPointError, load_setpoint, save_setpoint
from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig

KIN = ScaraKinematics()
RIG = StereoRig()
Q_GOAL = np.array([0.3, 1.2, 0.1, 0.2])


def features_at(points, q):
    return ideal_features(points, KIN, RIG, q)


def setpoint_of(points):
    goal = features_at(points, Q_GOAL)
    return SetPoint(goal.left, goal.right, goal.points, "aruco")


@pytest.mark.parametrize("settings", [ServoSettings(), ServoSettings(mode="mono"), ServoSettings(interaction_at="mean"),
                                      ServoSettings(mode="mono", mono_depth="constant", constant_depth=0.2),
                                      ServoSettings(adaptive_gain=True)])
def test_servo_steps_converge_on_ideal_features(settings):
    points = table_square(KIN, RIG, Q_GOAL)
    setpoint = setpoint_of(points)
    q = Q_GOAL + np.array([0.1, -0.15, -0.03, 0.25])
    for _ in range(600):
        step = servo_step(features_at(points, q), setpoint, q, settings, KIN, RIG.camera, RIG.baseline,
                          RIG.flange_to_left, 1.0 / 30.0)
        q = q + step.command.velocity / 30.0
        if step.max_point_error_px < 0.5:
            break
    assert step.max_point_error_px < 0.5


@pytest.mark.parametrize("mode", ["stereo", "mono"])
def test_the_joint_residual_is_where_the_setpoint_is_met(mode):
    points = table_square(KIN, RIG, Q_GOAL)
    offset = np.array([0.004, -0.006, 0.003, 0.02])
    step = servo_step(features_at(points, Q_GOAL + offset), setpoint_of(points), Q_GOAL + offset,
                      ServoSettings(mode=mode), KIN, RIG.camera, RIG.baseline, RIG.flange_to_left, 1.0 / 30.0)
    assert step.max_point_error_px > 3.0
    np.testing.assert_allclose(step.joint_residual, -offset, atol=0.03 * np.abs(offset).max())


def test_adaptive_gain_has_visps_form_values_and_slope_at_zero():
    settings = ServoSettings(adaptive_gain=True, gain_at_zero=6.0, gain_at_infinity=2.0, gain_slope=0.3)
    assert settings.gain_for(0.0) == pytest.approx(6.0)
    assert settings.gain_for(1e4) == pytest.approx(2.0)
    h = 1e-4
    assert (settings.gain_for(h) - settings.gain_for(0.0)) / h == pytest.approx(-0.3, rel=1e-3)
    assert settings.gain_for(10.0) == pytest.approx(4.0 * np.exp(-0.3 * 10.0 / 4.0) + 2.0)
    assert ServoSettings(adaptive_gain=False, gain=0.7).gain_for(123.0) == 0.7


def test_servo_refuses_missing_features_and_bad_settings():
    points = table_square(KIN, RIG, Q_GOAL)
    features = features_at(points, Q_GOAL)
    features.valid[2] = False
    with pytest.raises(IbvsInputError):
        servo_step(features, setpoint_of(points), Q_GOAL, ServoSettings(), KIN, RIG.camera, RIG.baseline,
                   RIG.flange_to_left, 1.0 / 30.0)
    with pytest.raises(IbvsInputError):
        ServoSettings(mode="tri")


def test_setpoint_files_round_trip_and_refuse_bad_content(tmp_path):
    setpoint = setpoint_of(table_square(KIN, RIG, Q_GOAL))
    save_setpoint(setpoint, tmp_path / "sp.yaml")
    loaded = load_setpoint(tmp_path / "sp.yaml")
    np.testing.assert_allclose(loaded.left, setpoint.left)
    np.testing.assert_allclose(loaded.points, setpoint.points)
    assert loaded.target_model == "aruco"
    text = (tmp_path / "sp.yaml").read_text()
    (tmp_path / "bad.yaml").write_text(text.replace("u_r:", "u_r: .nan\n  u_x:", 1))
    with pytest.raises(SetPointError, match="bad.yaml"):
        load_setpoint(tmp_path / "bad.yaml")
    (tmp_path / "empty.yaml").write_text("features: []\n")
    with pytest.raises(SetPointError, match="features"):
        load_setpoint(tmp_path / "empty.yaml")
    with pytest.raises(SetPointError, match="cannot read"):
        load_setpoint(tmp_path / "absent.yaml")


def test_the_law_acts_on_the_error_at_the_actuation_time():
    """With a horizon h and the joint velocity already commanded, the step equals (to first order) the step on
    the features the camera will see after moving for h; the reported error stays the measured one."""
    points = table_square(KIN, RIG, Q_GOAL)
    setpoint = setpoint_of(points)
    q = Q_GOAL + np.array([0.05, -0.04, -0.01, 0.06])
    moving = np.array([0.2, -0.3, 0.02, 0.4])
    horizon = 0.03
    settings = ServoSettings(adaptive_gain=False, gain=3.0)
    step = lambda features, h, velocity: servo_step(features, setpoint, q, settings, KIN, RIG.camera, RIG.baseline,
                                                    RIG.flange_to_left, 1.0 / 30.0, horizon=h,
                                                    previous_velocity=velocity)
    now = step(features_at(points, q), 0.0, None)
    compensated = step(features_at(points, q), horizon, moving)
    future = step(features_at(points, q + moving * horizon), 0.0, None)
    assert compensated.max_point_error_px == now.max_point_error_px
    change = np.linalg.norm(future.command.velocity - now.command.velocity)
    assert change > 0.01
    assert np.linalg.norm(compensated.command.velocity - future.command.velocity) < 0.05 * change


def test_the_loops_delay_caps_the_gain():
    from ibvs_controller.servo import delay_gain_cap

    assert delay_gain_cap(0.0) == float("inf")
    assert delay_gain_cap(0.1) == pytest.approx(1.0 / (np.e * 0.1))
    points = table_square(KIN, RIG, Q_GOAL)
    q = Q_GOAL + np.array([0.05, -0.04, -0.01, 0.06])
    capped = servo_step(features_at(points, q), setpoint_of(points), q, ServoSettings(), KIN, RIG.camera, RIG.baseline,
                        RIG.flange_to_left, 1.0 / 30.0, max_gain=delay_gain_cap(0.1))
    assert capped.gain == pytest.approx(3.679, abs=1e-3)
