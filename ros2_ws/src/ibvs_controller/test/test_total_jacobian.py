"""J_T = J_p M J_R (Eq. 33) against finite differences of features seen through forward kinematics."""
import numpy as np
import pytest

from finite_difference import central_difference_jacobian
from ibvs_controller.interaction import stack_features
from ibvs_controller.kinematic_loop import camera_points, interaction_for, observe
from ibvs_controller.total_jacobian import total_jacobian
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig

KIN = ScaraKinematics()


def scene(q, rig, count=4, seed=0):
    """World points on the table in view of the left camera at q."""
    rng = np.random.default_rng(seed)
    base_to_left = KIN.forward(q) @ rig.flange_to_left
    depth = base_to_left[2, 3]
    local = np.column_stack([rng.uniform(-0.03, 0.03, (count, 2)), np.zeros(count)])
    local[:, 0] += 0.03
    centre = base_to_left[:3, 3] + depth * base_to_left[:3, 2] / -base_to_left[2, 2]
    return centre + local


CONFIGURATIONS = np.random.default_rng(7).uniform([-1.5, -1.5, 0.0, -3.0], [1.5, 1.5, 0.15, 3.0], (25, 4))


@pytest.mark.parametrize("mode, verge_deg", [("mono", 0.0), ("stereo", 0.0), ("stereo", 10.0)])
@pytest.mark.parametrize("q", CONFIGURATIONS)
def test_total_jacobian_matches_finite_differences(q, mode, verge_deg):
    rig = StereoRig(verge_angle=np.deg2rad(verge_deg))
    points = scene(q, rig)
    left, right = observe(points, KIN, rig, q)
    depth = camera_points(points, KIN, q, rig.flange_to_left)[:, 2]
    analytic = total_jacobian(interaction_for(mode, rig, left, right, depth), KIN, q, rig.flange_to_left)
    numeric = central_difference_jacobian(lambda x: stack_features(*observe(points, KIN, rig, x), mode), q)
    assert analytic.shape == (len(points) * (2 if mode == "mono" else 4), 4)
    assert np.abs(analytic - numeric).max() <= 1e-6 * np.abs(analytic).max()
