"""``sim_setpoint``: the set-point and task parameters of a simulated scenario, from its ground truth.

The servo pose puts the camera rig's centre above the part's centre (the part in the middle of both
views), ``--clearance`` metres above the suction contact, with the flange yaw of the part; the desired
features are the part's features seen from that pose through the scenario's (rectified) stereo rig. Also
computed: the grasp offset (the tool moves by the rig's offset over the part, then down by the clearance),
the place set-point (the fixture's marker seen with the tool above the fixture, same height, the
fixture's yaw) and a deliberately coarse taught approach to it (``place_joints``: off by a few cm and
degrees, as a hand-taught pose would be; the servo on the fixture's marker does the fine part). Writes
both set-point YAMLs and a parameter file for ``ibvs_controller``.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from ibvs_controller.setpoint import SetPoint, save_setpoint
from ibvs_core.files import write_atomically
from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import homogeneous, invert_transform, rot_z
from scara_description.urdf import TOOL_LENGTH
from scara_driver_sim.scenario import PartTrajectory, Scenario, load_scenario
from scara_driver_sim.world import fixture_marker_pose, part_features
from stereo_camera.calibration_io import (
    CameraCalibration,
    StereoExtrinsics,
    save_camera_info_yaml,
    save_extrinsics_yaml,
)
from stereo_camera.rectification import StereoRectifier

CONTACT_GAP = 0.003


COARSE_APPROACH_ERROR = np.array([0.03, -0.03, 0.0, 0.05])


def scenario_calibration(scenario: Scenario) -> tuple[CameraCalibration, StereoExtrinsics]:
    """The ground-truth calibration of the scenario's cameras (both the same) and of the pair."""
    spec = scenario.camera
    rig = scenario.camera.rig()
    k = rig.camera.matrix
    calibration = CameraCalibration("sim", spec.width, spec.height, k, "plumb_bob", np.array(spec.distortion),
                                    np.eye(3), np.hstack([k, np.zeros((3, 1))]))
    left_to_right = rig.left_to_right
    return calibration, StereoExtrinsics(left_to_right[:3, :3].T, -left_to_right[:3, :3].T @ left_to_right[:3, 3])


def save_scenario_calibration(scenario: Scenario, folder: Path) -> dict[str, str]:
    """Write the scenario's calibration files into ``folder``; returns the stereo_camera parameters."""
    calibration, extrinsics = scenario_calibration(scenario)
    paths = {"left_calibration": folder / "left.yaml", "right_calibration": folder / "right.yaml",
             "extrinsics": folder / "extrinsics.yaml"}
    save_camera_info_yaml(calibration, paths["left_calibration"])
    save_camera_info_yaml(calibration, paths["right_calibration"])
    save_extrinsics_yaml(extrinsics, calibration.width, calibration.height, paths["extrinsics"])
    return {name: str(path.resolve()) for name, path in paths.items()}


class GroundTruthView:
    """What the scenario's stereo rig sees, from ground truth: the (rectified) pixels of world points with the
    SCARA at joints ``q``, through the ideal cameras the simulator renders with (their distortion included)."""

    def __init__(self, scenario: Scenario, source: str = "") -> None:
        self.scenario = scenario
        self.rig = scenario.camera.rig()
        self.kinematics = ScaraKinematics()
        calibration, extrinsics = scenario_calibration(scenario)
        self.rectifier = StereoRectifier(calibration, calibration, extrinsics)
        self.source = source

    @property
    def flange_to_rectified_left(self) -> np.ndarray:
        """The left rectified optical frame in the flange frame."""
        return self.rig.flange_to_left @ homogeneous(self.rectifier.left_rotation.T, np.zeros(3))

    def setpoint(self, q: np.ndarray, world_points: np.ndarray, model: str) -> SetPoint:
        """The features of ``world_points`` (N x 3, base frame) seen with the SCARA at ``q``, as a set-point."""
        left, right, in_left = self._project(q, world_points)
        return SetPoint(left=left, right=right, points=in_left @ self.rectifier.left_rotation.T, target_model=model,
                        calibration_id=self.rectifier.pair_id, source=self.source)

    def part_pixels(self, q: np.ndarray, part_pose: tuple[float, float, float]) -> np.ndarray:
        """The rectified pixels (features x 4: u_l, v_l, u_r, v_r) of the scenario's part at table pose
        ``(x, y, yaw)`` with the SCARA at ``q``."""
        left, right, _ = self._project(q, part_world_points(self.scenario.part, *part_pose))
        return np.hstack([left, right])

    def _project(self, q: np.ndarray, world_points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        flange = self.kinematics.forward(q)
        spec, camera = self.scenario.camera, self.rig.camera
        pixels, in_left = [], None
        for side, mount in (("left", self.rig.flange_to_left), ("right", self.rig.flange_to_right)):
            world_to_camera = invert_transform(flange @ mount)
            points = world_points @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
            in_left = points if side == "left" else in_left
            raw = camera.project(points) if not any(spec.distortion) else _distorted(points, camera.matrix,
                                                                                       spec.distortion)
            pixels.append(self.rectifier.rectify_points(side, raw))
        return pixels[0], pixels[1], in_left


def part_world_points(model: str, x: float, y: float, yaw: float) -> np.ndarray:
    """The feature points (N x 3, base frame) of a part of ``model`` lying on the table at ``(x, y, yaw)``."""
    pose = homogeneous(rot_z(yaw), np.array([x, y, 0.0]))
    return part_features(model).points @ pose[:3, :3].T + pose[:3, 3]


def scenario_setpoint(scenario_path: Path, clearance: float) -> tuple[SetPoint, SetPoint, dict, np.ndarray]:
    """Pick set-point, place set-point (on the fixture's marker), controller parameters and servo joints."""
    scenario = load_scenario(scenario_path)
    view = GroundTruthView(scenario, source=f"ground truth of {scenario_path.name}")
    kinematics = view.kinematics
    elbow_up = scenario.robot_start[1] >= 0.0
    rig_offset = view.rig.flange_to_rig[:3, 3]
    x, y, yaw = PartTrajectory(scenario).pose(0.0)
    features = part_features(scenario.part).points
    flange_height = float(features[:, 2].max()) + TOOL_LENGTH + CONTACT_GAP + clearance
    flange_rotation = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    flange_xy = np.array([x, y, 0.0]) - flange_rotation @ rig_offset
    q_servo = kinematics.inverse(np.array([flange_xy[0], flange_xy[1], flange_height]), yaw, elbow_up=elbow_up)
    pick = view.setpoint(q_servo, part_world_points(scenario.part, x, y, yaw), scenario.part)
    fx, fy, fyaw = scenario.fixture
    q_place = kinematics.inverse(np.array([fx, fy, flange_height]), fyaw, elbow_up=elbow_up)
    marker_pose = fixture_marker_pose(scenario)
    marker_points = part_features("aruco").points @ marker_pose[:3, :3].T + marker_pose[:3, 3]
    place = view.setpoint(q_place, marker_points, "aruco")
    parameters = {"grasp_offset": [float(rig_offset[0]), float(rig_offset[1]), float(clearance)],
                  "place_joints": [float(v) for v in q_place + COARSE_APPROACH_ERROR]}
    return pick, place, parameters, q_servo


def _distorted(points: np.ndarray, k: np.ndarray, distortion) -> np.ndarray:
    import cv2

    pixels, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), k, np.array(distortion))
    return pixels.reshape(-1, 2)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="sim_setpoint", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, required=True)
    parser.add_argument("--clearance", type=float, default=0.08, help="servo height above the grasp (m)")
    parser.add_argument("--out", type=Path, required=True, help="set-point YAML to write")
    parser.add_argument("--params-out", type=Path, required=True, help="ibvs_controller parameter file to write")
    args = parser.parse_args(argv)
    pick, place, parameters, q_servo = scenario_setpoint(args.scenario, args.clearance)
    place_path = args.out.with_name(args.out.stem + "_place" + args.out.suffix)
    save_setpoint(pick, args.out)
    save_setpoint(place, place_path)
    parameters = {"setpoint_file": str(args.out.resolve()), "place_setpoint_file": str(place_path.resolve()),
                  "target_model": pick.target_model, **parameters}
    write_atomically(args.params_out, yaml.safe_dump({"ibvs_controller": {"ros__parameters": parameters}}))
    print(f"servo joints {np.round(q_servo, 4).tolist()}, set-points {args.out} and {place_path}, "
          f"parameters {args.params_out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
