"""Jogging without ROS: tool moves in the flange frame, limits, hold-to-move timing and --move steps."""
import numpy as np
import pytest

from ibvs_tools.jogging import FIRST_REPEAT_S, REPEAT_S, JogError, KeyHold, MoveStep, held_at_limits, tool_velocity, toward
from scara_description.kinematics import ScaraKinematics

KIN = ScaraKinematics()
Q = np.array([0.2, 1.5, 0.05, 0.3])


@pytest.mark.parametrize("axis", range(4))
def test_a_tool_jog_moves_the_flange_along_its_own_axis_only(axis):
    velocity = tool_velocity(axis, 1.0, 0.5, Q, KIN)
    dt = 1e-4
    before, after = KIN.forward(Q), KIN.forward(Q + velocity * dt)
    local = np.linalg.inv(before) @ after
    motion = np.array([*local[:3, 3], np.arctan2(local[1, 0], local[0, 0])]) / dt
    expected = np.zeros(4)
    expected[axis] = 0.025 if axis < 3 else 0.25
    np.testing.assert_allclose(motion, expected, atol=2e-3 * (1 if axis < 3 else 10))
    assert np.all(np.abs(velocity) <= KIN.velocity_limits + 1e-12)


def test_a_fast_tool_jog_is_scaled_into_the_velocity_limits_keeping_its_direction():
    slow, fast = tool_velocity(0, 1.0, 0.1, Q, KIN, linear_speed=1.0), tool_velocity(0, 1.0, 1.0, Q, KIN,
                                                                                    linear_speed=100.0)
    assert np.max(np.abs(fast) / KIN.velocity_limits) == pytest.approx(1.0)
    np.testing.assert_allclose(fast / np.linalg.norm(fast), slow / np.linalg.norm(slow), atol=1e-9)


def test_a_joint_at_a_limit_is_not_driven_further_into_it():
    q = KIN.upper.copy()
    q[1] = 0.5
    held = held_at_limits(np.array([0.1, 0.1, 0.1, -0.1]), q, KIN)
    np.testing.assert_allclose(held, [0.0, 0.1, 0.0, -0.1])


def test_a_held_key_moves_until_its_repeats_stop():
    hold = KeyHold()
    hold.press("u", 10.0)
    assert hold.active(10.0 + FIRST_REPEAT_S - 0.01) == "u", "the terminal's repeat delay"
    hold.press("u", 10.5)
    assert hold.active(10.5 + REPEAT_S - 0.01) == "u"
    assert hold.active(10.5 + REPEAT_S + 0.01) == "", "released: the repeats stopped"
    hold.press("j", 11.0)
    hold.release()
    assert hold.active(11.0) == ""


def test_move_steps_parse_and_reach_their_target():
    step = MoveStep.parse("joint:elbow:-0.2")
    np.testing.assert_allclose(step.target(Q, KIN), Q + [0.0, -0.2, 0.0, 0.0])
    tool = MoveStep.parse("tool:x:0.02").target(Q, KIN)
    local = np.linalg.inv(KIN.forward(Q)) @ KIN.forward(tool)
    np.testing.assert_allclose(local[:3, 3], [0.02, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(local[:3, :3], np.eye(3), atol=1e-9)
    turn = MoveStep.parse("tool:yaw:0.1").target(Q, KIN)
    local = np.linalg.inv(KIN.forward(Q)) @ KIN.forward(turn)
    assert np.arctan2(local[1, 0], local[0, 0]) == pytest.approx(0.1)
    q = Q.copy()
    for _ in range(400):
        velocity, reached = toward(tool, q, 0.3, KIN)
        if reached:
            break
        assert np.all(np.abs(velocity) <= 0.3 * KIN.velocity_limits + 1e-12)
        q = q + velocity * 0.02
    assert reached and np.allclose(q, tool, atol=1e-3)


@pytest.mark.parametrize("text", ["joint:knee:0.1", "tool:w:0.1", "joint:elbow", "joint:elbow:far",
                                  "joint:quill:-0.2"])
def test_bad_steps_and_steps_out_of_the_limits_are_refused(text):
    with pytest.raises(JogError):
        MoveStep.parse(text).target(Q, KIN)
