"""How the per-frame cost grows: vision and control at 320x240, 640x480 and 1280x720, and the control-law step
and the estimator update for 4, 8 and 16 points (synthetic features). One core; prints a table, writes JSON.

Vision per frame, as the nodes do it: grey conversion of the rendered rgb pair, rectification of the grey
pair (maps computed once), ArUco detection in both images (each in the window of its last features, as the
tracker does while it follows the part), epipolar matching and triangulation. Control per frame: one stereo
servo step (interaction matrix, total Jacobian, limited law) on the frame's four detected corners, toward a
set-point 10 px away.
Points: the stereo servo step and one EKF update + predict per point for N points on a circle under the camera.

    python benchmarks/scaling.py --json results/scaling.json [--repeats 30]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from feature_tracker.preprocessing import DetectionImage
from feature_tracker.region import RegionOfInterestDetector
from feature_tracker.targets import make_target
from ibvs_controller.kinematic_loop import ideal_features
from ibvs_controller.servo import ServoSettings, servo_step
from ibvs_controller.setpoint import SetPoint
from ibvs_core.features import StereoFeatures
from ibvs_core.files import write_atomically
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_driver_sim.scenario import CameraSpec, Scenario
from scara_driver_sim.world import SimWorld
from stereo_camera.calibration_io import CameraCalibration, StereoExtrinsics
from stereo_camera.rectification import StereoRectifier
from target_predictor.estimators import make_estimator

RESOLUTIONS = ((320, 240), (640, 480), (1280, 720))
POINT_COUNTS = (4, 8, 16)
KIN = ScaraKinematics()
Q = np.array([0.2, 1.5, 0.05, 0.3])


def timed_ms(function, repeats: int) -> dict[str, float]:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    array = 1e3 * np.array(samples)
    return {"median_ms": float(np.median(array)), "p99_ms": float(np.percentile(array, 99))}


def circle_points(count: int, rig: StereoRig, q: np.ndarray, radius: float = 0.02) -> np.ndarray:
    """``count`` points on a circle on the table, under the left camera."""
    centre = (KIN.forward(q) @ rig.flange_to_left)[:3, 3]
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles),
                            np.zeros(count)])


def servo_ms(features: StereoFeatures, setpoint: SetPoint, rig: StereoRig, repeats: int) -> dict[str, float]:
    return timed_ms(lambda: servo_step(features, setpoint, Q, ServoSettings(), KIN, rig.camera, rig.baseline,
                                       rig.flange_to_left, 1.0 / 30.0), repeats)


def vision_and_control(width: int, height: int, repeats: int) -> dict:
    scale = width / 640.0
    spec = CameraSpec(width=width, height=height, fx=622.0 * scale, fy=622.0 * scale, cx=width / 2.0,
                      cy=height / 2.0 + 0.5)
    robot_start = tuple(Q)
    rig = StereoRig(camera=dataclasses.replace(StereoRig().camera, width=width, height=height, fx=spec.fx, fy=spec.fy,
                                               cx=spec.cx, cy=spec.cy))
    centre = KIN.forward(Q) @ rig.flange_to_rig
    world = SimWorld(Scenario(part="aruco", robot_start=robot_start, part_start=(centre[0, 3], centre[1, 3], 0.3),
                              camera=spec, seed=1), renderer="tiny")
    try:
        left, right = world.render()
        camera, baseline = world.camera, world.rig.baseline
    finally:
        world.close()
    k = camera.matrix
    calibration = CameraCalibration("c", width, height, k, "plumb_bob", np.zeros(5), np.eye(3),
                                    np.hstack([k, np.zeros((3, 1))]))
    rectifier = StereoRectifier(calibration, calibration, StereoExtrinsics(np.eye(3), np.array([-baseline, 0, 0])))
    detectors = [RegionOfInterestDetector(make_target("aruco")) for _ in range(2)]
    settings = MatchingSettings()

    def frame():
        grey = rectifier.rectify(*(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) for image in (left, right)))
        return match_and_triangulate(detectors[0].detect(DetectionImage(grey[0])),
                                     detectors[1].detect(DetectionImage(grey[1])), camera, baseline, settings)[0]

    features = frame()
    setpoint = SetPoint(features.left + 10.0, features.right + 10.0, features.points, "aruco")
    return {"width": width, "height": height, "features_found": int(features.valid.sum()),
            "vision": timed_ms(frame, repeats), "control": servo_ms(features, setpoint, rig, repeats)}


def points_cost(count: int, repeats: int) -> dict:
    rig = StereoRig()
    points = circle_points(count, rig, Q)
    goal = ideal_features(points, KIN, rig, Q + np.array([0.02, -0.02, 0.0, 0.05]))
    setpoint = SetPoint(goal.left, goal.right, goal.points, "aruco")
    estimators = [make_estimator("ekf") for _ in range(count)]
    clock = {"t": 0.0}

    def update_all():
        clock["t"] += 1.0 / 30.0
        for k, estimator in enumerate(estimators):
            estimator.update(clock["t"], points[k, :2] + 0.001 * np.sin(clock["t"]))
            estimator.predict(clock["t"] + 0.03)

    update_all()
    return {"points": count, "control_step": servo_ms(ideal_features(points, KIN, rig, Q), setpoint, rig, repeats),
            "ekf_update_predict": timed_ms(update_all, repeats)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("results/scaling.json"))
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    report = {"resolutions": [vision_and_control(w, h, args.repeats) for w, h in RESOLUTIONS],
              "points": [points_cost(n, 10 * args.repeats) for n in POINT_COUNTS]}
    print("| image size | features found | vision per pair, median / p99 (ms) | control step, median / p99 (ms) |")
    print("|---|---|---|---|")
    for row in report["resolutions"]:
        print(f"| {row['width']}x{row['height']} | {row['features_found']} | {row['vision']['median_ms']:.2f} / "
              f"{row['vision']['p99_ms']:.2f} | {row['control']['median_ms']:.3f} / {row['control']['p99_ms']:.3f} |")
    print()
    print("| points | control step, median / p99 (ms) | EKF update + predict, all points, median / p99 (ms) |")
    print("|---|---|---|")
    for row in report["points"]:
        print(f"| {row['points']} | {row['control_step']['median_ms']:.3f} / {row['control_step']['p99_ms']:.3f} | "
              f"{row['ekf_update_predict']['median_ms']:.3f} / {row['ekf_update_predict']['p99_ms']:.3f} |")
    write_atomically(args.json, json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
