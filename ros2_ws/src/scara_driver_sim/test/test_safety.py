"""The driver's safety layer: validation, watchdog, e-stop latch, velocity, acceleration and position limits."""
import numpy as np
import pytest

from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_driver_sim.safety import CommandRejected, SafetyGate, velocities_from_array, velocities_from_named

KIN = ScaraKinematics()
STIFF = ScaraKinematics(acceleration_limits=np.full(4, 1e9))
NAMES = KIN.joint_names
MID = 0.5 * (KIN.lower + KIN.upper)


def gate(kinematics=STIFF, **kwargs):
    """A gate whose acceleration limits are out of the way (the other limits' tests), unless told."""
    return SafetyGate(JointLimits.from_kinematics(kinematics), **kwargs)


def test_the_output_ramps_within_the_acceleration_limits_and_a_jump_is_counted():
    g = gate(KIN)
    wanted = np.array([1.0, -1.0, 0.1, 2.0])
    g.submit(np.zeros(4), now=0.0)
    g.submit(wanted, now=0.01)
    assert g.counters.acceleration_violations == 1
    previous, period = np.zeros(4), 1.0 / 240.0
    for step in range(200):
        out = g.output(MID, 0.01 + step * period * 0.0, period)
        assert np.all(np.abs(out - previous) <= KIN.acceleration_limits * period * (1 + 1e-9))
        change = out - previous
        if np.any(change):
            np.testing.assert_allclose(change / np.linalg.norm(change), wanted / np.linalg.norm(wanted), atol=1e-9)
        previous = out
    np.testing.assert_allclose(out, wanted)
    g.submit(wanted + 1e-3, now=0.02)
    assert g.counters.acceleration_violations == 1


def test_a_watchdog_stop_brakes_within_the_acceleration_limits_an_estop_at_once():
    g = gate(KIN, watchdog_timeout=0.05)
    g.submit(np.array([0.5, 0.0, 0.0, 0.0]), now=0.0)
    for _ in range(100):
        g.output(MID, 0.0, 0.01)
    assert g.output(MID, 0.0, 0.01)[0] == pytest.approx(0.5)
    braking = g.output(MID, 0.2, 0.01)[0]
    assert braking == pytest.approx(0.5 - KIN.acceleration_limits[0] * 0.01)
    g.estop()
    assert not np.any(g.output(MID, 0.21, 0.01))


def test_named_commands_are_reordered():
    velocities = velocities_from_named(list(reversed(NAMES)), [4.0, 3.0, 2.0, 1.0], NAMES)
    np.testing.assert_array_equal(velocities, [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize("names, velocities", [
    (["shoulder_joint", "elbow_joint", "quill_joint", "bogus"], [0, 0, 0, 0]),
    (list(NAMES), [0.0, 0.0, 0.0]),
    (["shoulder_joint"] * 4, [0, 0, 0, 0]),
    (list(NAMES), [0.0, np.nan, 0.0, 0.0]),
    (list(NAMES), [0.0, 0.0, np.inf, 0.0]),
    ([], [0.0, 0.0]),
])
def test_malformed_commands_are_rejected(names, velocities):
    with pytest.raises(CommandRejected):
        velocities_from_named(names, velocities, NAMES)


def test_array_command_needs_one_value_per_joint():
    with pytest.raises(CommandRejected):
        velocities_from_array([0.1, 0.2], 4)
    np.testing.assert_array_equal(velocities_from_array([0.1, 0.2, 0.0, 0.0], 4), [0.1, 0.2, 0.0, 0.0])


def test_watchdog_zeroes_the_command_after_its_timeout():
    g = gate(watchdog_timeout=0.1)
    g.submit(np.array([0.2, 0.0, 0.0, 0.0]), now=10.0)
    np.testing.assert_array_equal(g.output(MID, 10.09, 0.01), [0.2, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(g.output(MID, 10.11, 0.01), np.zeros(4))
    assert g.watchdog_tripped and g.counters.watchdog_trips == 1
    g.submit(np.array([0.1, 0.0, 0.0, 0.0]), now=10.2)
    assert not g.watchdog_tripped and g.output(MID, 10.21, 0.01)[0] == 0.1


def test_estop_latches_until_released_and_needs_a_new_command():
    g = gate()
    g.submit(np.ones(4) * 0.1, now=0.0)
    g.estop()
    g.submit(np.ones(4) * 0.1, now=0.01)
    np.testing.assert_array_equal(g.output(MID, 0.02, 0.01), np.zeros(4))
    g.release_estop()
    np.testing.assert_array_equal(g.output(MID, 0.03, 0.01), np.zeros(4))
    g.submit(np.ones(4) * 0.1, now=0.04)
    assert np.all(g.output(MID, 0.05, 0.01) == 0.1)


def test_velocity_limit_scales_and_keeps_direction():
    g = gate()
    command = np.array([6.0, -2.0, 0.1, 1.0])
    g.submit(command, now=0.0)
    out = g.output(MID, 0.0, 0.01)
    assert np.max(np.abs(out) / KIN.velocity_limits) == pytest.approx(1.0)
    np.testing.assert_allclose(out / np.linalg.norm(out), command / np.linalg.norm(command))
    assert g.counters.velocity_clamps == 1


def test_a_joint_at_its_limit_only_moves_back():
    g = gate()
    q = MID.copy()
    q[2] = KIN.upper[2]
    g.submit(np.array([0.0, 0.0, 0.2, 0.0]), now=0.0)
    assert g.output(q, 0.0, 0.01)[2] == 0.0
    g.submit(np.array([0.0, 0.0, -0.2, 0.0]), now=0.0)
    assert g.output(q, 0.0, 0.01)[2] == pytest.approx(-0.2)


def test_random_commands_never_cross_a_limit():
    rng = np.random.default_rng(0)
    g = gate()
    q = MID.copy()
    period = 1.0 / 240.0
    for step in range(5000):
        if step % 20 == 0:
            g.submit(rng.normal(size=4) * KIN.velocity_limits * 3.0, now=step * period)
        q = q + g.output(q, step * period, period) * period
        assert np.all(q >= KIN.lower - 1e-12) and np.all(q <= KIN.upper + 1e-12)
    assert g.counters.position_clamps > 0 and g.counters.velocity_clamps > 0


def test_stale_and_future_stamps_are_rejected():
    g = gate(max_command_age=0.5)
    with pytest.raises(CommandRejected):
        g.submit(np.zeros(4), now=0.0, stamp_age=0.6)
    with pytest.raises(CommandRejected):
        g.submit(np.zeros(4), now=0.0, stamp_age=-100.0)
    g.submit(np.zeros(4), now=0.0, stamp_age=0.1)
    assert g.counters.rejected == 2 and g.counters.accepted == 1 and "future" in g.counters.last_rejection


def test_a_late_answer_to_an_earlier_frame_never_replaces_a_newer_command():
    g = gate()
    g.submit(np.array([0.1, 0.0, 0.0, 0.0]), now=0.0, stamp=2.0)
    g.submit(np.array([0.5, 0.0, 0.0, 0.0]), now=0.01, stamp=1.9)
    assert g.counters.out_of_order == 1 and g.counters.accepted == 1
    assert g.output(MID, 0.01, 0.01)[0] == pytest.approx(0.1)
    g.submit(np.array([0.2, 0.0, 0.0, 0.0]), now=0.02, stamp=2.1)
    g.submit(np.array([0.3, 0.0, 0.0, 0.0]), now=0.03)
    assert g.output(MID, 0.03, 0.01)[0] == pytest.approx(0.3), "unstamped commands are not ordered"
