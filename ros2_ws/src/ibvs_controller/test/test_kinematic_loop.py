"""Closed loop of the math core (no ROS, no PyBullet): mono and stereo converge, limits hold."""
import dataclasses

import numpy as np
import pytest

from ibvs_controller.kinematic_loop import run_kinematic_loop, table_square
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig

KIN = ScaraKinematics()
Q_GOAL = np.array([0.3, 1.2, 0.1, 0.2])
DISPLACEMENT = np.array([0.15, -0.2, -0.05, 0.3])


@pytest.mark.parametrize("mode, verge_deg", [("mono", 0.0), ("stereo", 0.0), ("stereo", 10.0)])
def test_law_converges_below_half_a_pixel(mode, verge_deg):
    rig = StereoRig(verge_angle=np.deg2rad(verge_deg))
    result = run_kinematic_loop(table_square(KIN, rig, Q_GOAL), Q_GOAL + DISPLACEMENT, Q_GOAL, mode, rig=rig)
    assert result.errors_px[0] > 50.0
    assert result.converged and result.final_error_px < 0.5
    assert result.max_position_excess <= 0.0 and result.max_velocity_ratio <= 1.0 + 1e-9


def test_mono_with_current_depth_converges_too():
    rig = StereoRig()
    result = run_kinematic_loop(table_square(KIN, rig, Q_GOAL), Q_GOAL + DISPLACEMENT, Q_GOAL, "mono", rig=rig,
                                mono_depth="current")
    assert result.converged and result.final_error_px < 0.5


@pytest.mark.parametrize("mode", ["mono", "stereo"])
def test_limits_hold_when_the_goal_lies_beyond_them(mode):
    rig = StereoRig()
    tight = dataclasses.replace(KIN, upper=KIN.upper.copy(), velocity_limits=np.array([0.3, 0.3, 0.05, 0.4]))
    tight.upper[3] = Q_GOAL[3] - 0.1
    start = Q_GOAL + np.array([0.2, -0.25, -0.05, -0.6])
    result = run_kinematic_loop(table_square(KIN, rig, Q_GOAL), start, Q_GOAL, mode, kinematics=tight, rig=rig,
                                gain=3.0, duration=6.0)
    assert not result.converged
    assert result.position_limited_steps > 0 and result.velocity_limited_steps > 0
    assert result.max_position_excess <= 1e-12
    assert result.max_velocity_ratio <= 1.0 + 1e-9
    assert abs(result.joints[-1][3] - tight.upper[3]) < 1e-6
