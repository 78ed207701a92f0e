"""The shipped scenarios are servoable: the servo pose stays in reach and away from the arm's singularity."""
import numpy as np
import pytest

from ibvs_common.paths import package_share
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import rot_z
from scara_driver_sim.scenario import PartTrajectory, load_scenario

SCENARIOS = package_share("scara_driver_sim") / "config" / "scenarios"


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.yaml")))
def test_every_shipped_scenario_keeps_the_servo_pose_clear_of_the_stretched_arm(name):
    """Over 40 s of the part's path the servo pose stays reachable, the elbow at least 25 deg from straight."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    trajectory = PartTrajectory(scenario)
    kinematics = ScaraKinematics()
    offset = StereoRig().flange_to_rig[:3, 3]
    for t in np.arange(0.0, 40.0, 0.1):
        x, y, yaw = trajectory.pose(t)
        flange = np.array([x, y, 0.2]) - rot_z(yaw) @ np.diag([1.0, -1.0, -1.0]) @ offset
        q = kinematics.inverse(flange, yaw, elbow_up=True)
        assert abs(q[1]) > np.radians(25.0), f"{name} at t = {t:.1f} s: elbow {np.degrees(q[1]):.1f} deg"
