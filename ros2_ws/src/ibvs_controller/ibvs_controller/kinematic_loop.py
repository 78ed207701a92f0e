"""Kinematic closed loop of the IBVS law: ideal cameras, ideal joint-velocity tracking, no ROS.

It checks the math core end to end (projection -> interaction matrix -> J_T -> law -> joints) and is
the reference the ROS pipeline is compared with: whatever the pipeline adds (images, detection, DDS,
physics) shows up as the difference to this loop.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ibvs_controller.control_law import IbvsControlLaw
from ibvs_controller.interaction import (
    IBVS_MODES,
    general_stereo_interaction_matrix,
    interaction_matrix,
    stack_features,
)
from ibvs_controller.total_jacobian import total_jacobian
from ibvs_core.errors import IbvsInputError
from ibvs_core.features import StereoFeatures
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import invert_transform

MONO_DEPTHS = ("desired", "current")


def camera_points(world_points: np.ndarray, kinematics: ScaraKinematics, q: np.ndarray,
                  flange_to_camera: np.ndarray) -> np.ndarray:
    """Nx3 world (base-frame) points expressed in the camera frame at joint configuration ``q``."""
    base_to_camera = kinematics.forward(q) @ flange_to_camera
    homogeneous = np.column_stack([world_points, np.ones(len(world_points))])
    return (homogeneous @ invert_transform(base_to_camera).T)[:, :3]


def table_square(kinematics: ScaraKinematics, rig: StereoRig, q: np.ndarray,
                 half_side: float = 0.02) -> np.ndarray:
    """Four corners (4x3, base frame) of a square on the table (z = 0) under the rig centre at ``q``."""
    pose = kinematics.forward(q) @ rig.flange_to_rig
    centre = pose[:3, 3] * np.array([1.0, 1.0, 0.0])
    corners = np.array([centre + half_side * (sx * pose[:3, 0] + sy * pose[:3, 1])
                        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    corners[:, 2] = 0.0
    return corners


def observe(world_points: np.ndarray, kinematics: ScaraKinematics, rig: StereoRig,
            q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right Nx2 pixel features of the world points seen from ``q``."""
    left = rig.camera.project(camera_points(world_points, kinematics, q, rig.flange_to_left))
    right = rig.camera.project(camera_points(world_points, kinematics, q, rig.flange_to_right))
    return left, right


def ideal_features(world_points: np.ndarray, kinematics: ScaraKinematics, rig: StereoRig,
                   q: np.ndarray) -> StereoFeatures:
    """The matched features a perfect tracker would publish for these world points at joints ``q``."""
    left, right = observe(world_points, kinematics, rig, q)
    features = StereoFeatures.empty(len(world_points))
    features.valid[:] = True
    features.left, features.right = left, right
    features.points = camera_points(world_points, kinematics, q, rig.flange_to_left)
    return features


def interaction_for(mode: str, rig: StereoRig, left: np.ndarray, right: np.ndarray,
                    mono_depth: np.ndarray) -> np.ndarray:
    """Interaction matrix of the current features (twist of the left camera); raw features of a verged rig
    use the general stereo form."""
    if mode == "stereo" and not rig.is_parallel:
        return general_stereo_interaction_matrix(left, right, rig.camera, rig.camera, rig.left_to_right)
    return interaction_matrix(mode, left, right, mono_depth, rig.camera, rig.baseline)


@dataclass
class LoopResult:
    """Outcome and history of one kinematic run."""

    converged: bool
    convergence_time: float
    final_error_px: float
    max_position_excess: float
    max_velocity_ratio: float
    velocity_limited_steps: int = 0
    position_limited_steps: int = 0
    times: list[float] = field(default_factory=list)
    errors_px: list[float] = field(default_factory=list)
    joints: list[np.ndarray] = field(default_factory=list)


def run_kinematic_loop(world_points: np.ndarray, q_start: np.ndarray, q_goal: np.ndarray, mode: str,
                       kinematics: ScaraKinematics | None = None, rig: StereoRig | None = None,
                       gain: float = 1.0, period: float = 1.0 / 30.0, duration: float = 10.0,
                       tolerance_px: float = 0.5, mono_depth: str = "desired") -> LoopResult:
    """Servo from ``q_start`` until every feature is within ``tolerance_px`` of its view from ``q_goal``.

    ``mono_depth``: ``desired`` uses the depths at the goal (the paper's monocular case, Z not measured),
    ``current`` the true current depths. Convergence time is the first time the largest per-point pixel
    error drops below the tolerance.
    """
    if mode not in IBVS_MODES or mono_depth not in MONO_DEPTHS:
        raise IbvsInputError(f"mode must be one of {IBVS_MODES} and mono_depth one of {MONO_DEPTHS}")
    kinematics = kinematics or ScaraKinematics()
    rig = rig or StereoRig()
    law = IbvsControlLaw(JointLimits.from_kinematics(kinematics), gain=gain)
    goal_left, goal_right = observe(world_points, kinematics, rig, q_goal)
    desired = stack_features(goal_left, goal_right, mode)
    goal_depth = camera_points(world_points, kinematics, q_goal, rig.flange_to_left)[:, 2]
    q = np.array(q_start, dtype=float)
    result = LoopResult(False, float("nan"), float("nan"), 0.0, 0.0)
    for step in range(int(round(duration / period)) + 1):
        left, right = observe(world_points, kinematics, rig, q)
        error = stack_features(left, right, mode) - desired
        error_px = float(np.linalg.norm(error.reshape(-1, 2), axis=1).max())
        result.times.append(step * period)
        result.errors_px.append(error_px)
        result.joints.append(q.copy())
        if error_px < tolerance_px:
            result.converged, result.convergence_time = True, step * period
            break
        depth = goal_depth if mono_depth == "desired" else camera_points(
            world_points, kinematics, q, rig.flange_to_left)[:, 2]
        jac = total_jacobian(interaction_for(mode, rig, left, right, depth), kinematics, q, rig.flange_to_left)
        command = law.joint_velocity(jac, error, q, period)
        result.max_velocity_ratio = max(result.max_velocity_ratio,
                                        float(np.max(np.abs(command.velocity) / kinematics.velocity_limits)))
        result.velocity_limited_steps += command.velocity_scale < 1.0
        result.position_limited_steps += bool(command.position_limited)
        q = q + command.velocity * period
        excess = np.maximum(kinematics.lower - q, q - kinematics.upper).max()
        result.max_position_excess = max(result.max_position_excess, float(excess))
    result.final_error_px = result.errors_px[-1]
    return result
