"""The total Jacobian ``J_T = J_p . M . J_R`` of Eq. 33: joint velocities -> feature velocities."""
from __future__ import annotations

import numpy as np

from ibvs_core.validation import as_finite_array
from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import twist_transform


def flange_to_camera_twist(flange_pose: np.ndarray, flange_to_camera: np.ndarray) -> np.ndarray:
    """``M`` of Eq. 33: 6x6 map from the flange twist in the base frame to the camera twist in its frame.

    The flange twist is the output of :meth:`ScaraKinematics.jacobian` (linear velocity of the flange
    origin and angular velocity, both in base coordinates); the camera is rigidly mounted at
    ``flange_to_camera`` (its pose in the flange frame).
    """
    flange_pose = as_finite_array("flange_pose", flange_pose, (4, 4))
    flange_to_camera = as_finite_array("flange_to_camera", flange_to_camera, (4, 4))
    camera_rotation = flange_pose[:3, :3] @ flange_to_camera[:3, :3]
    camera_offset = flange_pose[:3, :3] @ flange_to_camera[:3, 3]
    return twist_transform(camera_rotation, camera_offset)


def total_jacobian(interaction_matrix: np.ndarray, kinematics: ScaraKinematics, q: np.ndarray,
                   flange_to_camera: np.ndarray) -> np.ndarray:
    """``J_T = J_p M J_R`` (Eq. 33), a kx4 matrix for a kx6 interaction matrix of the given camera.

    For the stereo matrix (twist of the left camera) pass the left camera's mount; for mono the camera's.
    """
    interaction_matrix = as_finite_array("interaction_matrix", interaction_matrix, (None, 6))
    mapping = flange_to_camera_twist(kinematics.forward(q), flange_to_camera)
    return interaction_matrix @ mapping @ kinematics.jacobian(q)
