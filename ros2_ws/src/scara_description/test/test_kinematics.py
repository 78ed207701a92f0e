"""SCARA forward kinematics, geometric Jacobian (against finite differences) and inverse kinematics."""
import re
from pathlib import Path

import numpy as np
import pytest

from finite_difference import central_difference_jacobian
from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import InvalidJointStateError, JointLimits, ScaraKinematics, UnreachablePoseError
from scara_description.transforms import vee, wrap_angle, yaw_of

KIN = ScaraKinematics()


def random_configurations(count, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(KIN.lower, KIN.upper, size=(count, 4))


def test_published_dimensions_and_limits():
    assert KIN.joint_names == ("shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint")
    np.testing.assert_allclose(np.rad2deg(KIN.upper[[0, 1, 3]]), [132.0, 145.0, 360.0])
    assert KIN.upper[2] - KIN.lower[2] == pytest.approx(0.15)
    np.testing.assert_allclose(KIN.forward(np.zeros(4))[:3, 3], [0.4, 0.0, KIN.flange_height])


def test_velocity_and_acceleration_limits_are_the_reference_firmwares():
    header = (Path(__file__).resolve().parents[4] / "firmware" / "include" / "scara_config.h").read_text()
    for name, limits in (("SCARA_VELOCITY_LIMIT", KIN.velocity_limits), ("SCARA_ACCELERATION_LIMIT",
                                                                           KIN.acceleration_limits)):
        values = re.search(rf"#define {name} {{([^}}]*)}}", header).group(1)
        np.testing.assert_allclose([float(v.strip().rstrip("f")) for v in values.split(",")], limits)


def test_acceleration_limiting_keeps_the_direction_of_the_change():
    limits = JointLimits.from_kinematics(KIN)
    previous = np.array([0.5, 0.0, 0.0, -1.0])
    wanted = np.array([-1.0, 1.5, 0.2, 2.0])
    reached, limited = limits.limit_acceleration(wanted, previous, 0.01)
    assert limited
    assert np.max(np.abs(reached - previous) / (KIN.acceleration_limits * 0.01)) == pytest.approx(1.0)
    np.testing.assert_allclose(np.cross((reached - previous)[:3], (wanted - previous)[:3]), 0.0, atol=1e-12)
    assert limits.limit_acceleration(previous + 1e-4, previous, 0.01) == (pytest.approx(previous + 1e-4), False)


def test_flange_points_down_and_quill_lowers_it():
    low = KIN.forward(np.array([0.2, 0.3, 0.1, 0.0]))
    high = KIN.forward(np.array([0.2, 0.3, 0.0, 0.0]))
    np.testing.assert_allclose(low[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
    assert high[2, 3] - low[2, 3] == pytest.approx(0.1)


@pytest.mark.parametrize("q", random_configurations(50))
def test_jacobian_matches_finite_differences(q):
    analytic = KIN.jacobian(q)
    linear = central_difference_jacobian(lambda x: KIN.forward(x)[:3, 3], q)
    rotation = KIN.forward(q)[:3, :3]
    angular = np.column_stack([
        vee(central_difference_jacobian(lambda x: KIN.forward(x)[:3, :3].reshape(-1), q)[:, i].reshape(3, 3)
            @ rotation.T)
        for i in range(4)])
    numeric = np.vstack([linear, angular])
    assert np.abs(analytic - numeric).max() <= 1e-6 * np.abs(analytic).max()


@pytest.mark.parametrize("q", random_configurations(20, seed=1))
def test_inverse_kinematics_round_trip(q):
    pose = KIN.forward(q)
    yaw = np.arctan2(pose[1, 0], pose[0, 0])
    elbow_up = q[1] >= 0.0
    solved = KIN.inverse(pose[:3, 3], yaw, elbow_up=elbow_up)
    np.testing.assert_allclose(KIN.forward(solved), pose, atol=1e-9)


@pytest.mark.parametrize("q", random_configurations(20, seed=2))
def test_planar_joint_velocities_move_the_flange_at_the_planar_twist_and_leave_the_quill(q):
    if abs(np.sin(q[1])) < 0.05:
        q = q + np.array([0.0, 0.3, 0.0, 0.0])
    twist = np.array([0.03, -0.02, 0.4])
    qdot = KIN.planar_joint_velocities(q, twist)
    np.testing.assert_allclose(KIN.jacobian(q) @ qdot, [twist[0], twist[1], 0.0, 0.0, 0.0, twist[2]], atol=1e-12)
    assert qdot[2] == 0.0


def test_planar_joint_velocities_refuse_the_straight_elbow():
    with pytest.raises(IbvsInputError, match="singular"):
        KIN.planar_joint_velocities(np.array([0.4, 0.0, 0.02, 0.0]), np.array([0.01, 0.0, 0.0]))


def test_inverse_kinematics_rejects_unreachable_points():
    with pytest.raises(UnreachablePoseError):
        KIN.inverse(np.array([0.5, 0.0, 0.2]), 0.0)
    with pytest.raises(UnreachablePoseError):
        KIN.inverse(np.array([0.3, 0.0, KIN.flange_height + 0.05]), 0.0)


@pytest.mark.parametrize("bad", [[0.0, 0.0, np.nan, 0.0], [0.0, np.inf, 0.0, 0.0], [0.0, 0.0, 0.0]])
def test_bad_joint_vectors_raise_a_named_error(bad):
    with pytest.raises(InvalidJointStateError):
        KIN.forward(bad)
    with pytest.raises(InvalidJointStateError):
        KIN.jacobian(bad)


def test_inconsistent_limits_are_refused():
    with pytest.raises(IbvsInputError):
        ScaraKinematics(lower=np.zeros(4), upper=np.zeros(4))
    with pytest.raises(IbvsInputError):
        ScaraKinematics(velocity_limits=np.array([1.0, 1.0, 0.0, 1.0]))


@pytest.mark.parametrize("angle, wrapped", [(0.0, 0.0), (3.0, 3.0), (3.5, 3.5 - 2 * np.pi), (-7.0, -7.0 + 2 * np.pi),
                                            (np.pi, -np.pi)])
def test_angles_wrap_into_minus_pi_to_pi_and_the_yaw_is_read_from_the_forward_kinematics(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped)
    q = np.array([0.4, -0.9, 0.03, 0.7])
    assert yaw_of(ScaraKinematics().forward(q)) == pytest.approx(wrap_angle(q[0] + q[1] + q[3]))
