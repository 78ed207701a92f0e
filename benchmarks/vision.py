"""Benchmark of the vision front end: timing, accuracy against the simulator's ground truth, calibration.

- time to rectify a 640x480 pair (maps computed once, remap per frame);
- time of detection + matching + triangulation per pair, for the ArUco part and the round part;
- the whole frame, raw rgb pair -> matched features, per part, as it was (the colour pair rectified, both
  images searched whole), with the grey pair rectified and each image searched in a window around its last
  features (``now``), and as the tracker runs by default (``raw``: the windows searched on the raw grey pair,
  only the feature points rectified), interleaved frame by frame on a moving part so that all see the same
  machine load;
- pixel error of detected features and depth error of triangulated points at 0.1-0.4 m, with image
  noise, with and without the paper's preprocessing (wavelet denoising, sharpening), and with window search;
- stereo calibration on OpenCV's sample pairs: RMS reprojection error and baseline in squares.
Prints the figures and writes JSON (default results/vision.json). One core.
"""
from __future__ import annotations

import argparse
import dataclasses
import glob
import json
import time
from pathlib import Path

import cv2
import numpy as np

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from feature_tracker.preprocessing import DetectionImage, preprocess
from feature_tracker.raw_points import PointRectifier
from feature_tracker.region import RegionOfInterestDetector
from feature_tracker.targets import make_target
from ibvs_core.files import write_atomically
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import invert_transform
from scara_driver_sim.scenario import CameraSpec, PathSpec, Scenario
from scara_driver_sim.world import SimWorld
from stereo_camera.calibration_io import CameraCalibration, StereoExtrinsics
from stereo_camera.rectification import StereoRectifier
from stereo_camera.stereo_calibration import Board, calibrate_stereo

SAMPLES = Path(__file__).resolve().parents[1] / "ros2_ws/src/stereo_camera/test/data/opencv_stereo_pairs"
PREPROCESSING = {"none": (False, 0.0), "wavelet": (True, 0.0), "sharpen": (False, 1.0), "wavelet+sharpen": (True, 1.0)}


def timed(function, repeats: int) -> float:
    """Median wall time (ms) of ``function()``."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return float(np.median(samples) * 1e3)


def rectification_ms(repeats: int) -> float:
    """Remap of a 640x480 rgb pair through maps of a distorted, verged calibration."""
    k = np.array([[622.0, 0, 320.0], [0, 622.0, 241.0], [0, 0, 1]])
    cal = CameraCalibration("c", 640, 480, k, "plumb_bob", np.array([0.12, -0.26, 0, 0, 0.10]), np.eye(3),
                            np.hstack([k, np.zeros((3, 1))]))
    angle = np.deg2rad(8.0)
    rotation = np.array([[np.cos(angle), 0, -np.sin(angle)], [0, 1, 0], [np.sin(angle), 0, np.cos(angle)]])
    rectifier = StereoRectifier(cal, cal, StereoExtrinsics(rotation, np.array([-0.06, 0.0, 0.004])))
    image = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    return timed(lambda: rectifier.rectify(image, image), repeats)


def world_at_depth(part: str, depth: float, noise: float, path: PathSpec | None = None) -> SimWorld:
    """A world whose camera looks at the part from ``depth`` metres (flange height adapted)."""
    top = 0.0045 if part == "aruco" else 0.0065
    kinematics = dataclasses.replace(ScaraKinematics(), flange_height=depth + top + 0.05)
    robot_start = (0.2, 1.5, 0.05, 0.3)
    rig_centre = kinematics.forward(np.array(robot_start)) @ StereoRig().flange_to_rig
    scenario = Scenario(part=part, robot_start=robot_start, part_start=(rig_centre[0, 3], rig_centre[1, 3], 0.4),
                        camera=CameraSpec(noise_std=noise), seed=1, path=path or PathSpec())
    return SimWorld(scenario, renderer="tiny", kinematics=kinematics)


def accuracy(part: str, depth: float, noise: float, frames: int) -> dict[str, dict[str, float]]:
    """Feature pixel error and depth error against ground truth, per preprocessing option."""
    world = world_at_depth(part, depth, noise)
    try:
        target = make_target(part)
        pose = world.camera_poses()[0]
        truth_camera = world.part_feature_points() @ invert_transform(pose)[:3, :3].T + invert_transform(pose)[:3, 3]
        truth_px = world.camera.project(truth_camera)
        rng = np.random.default_rng(2)
        images = [world.render(rng) for _ in range(frames)]
    finally:
        world.close()
    out = {}
    for name, (denoise, amount) in PREPROCESSING.items():
        pixel, depth_errors, misses = [], [], 0
        for left, right in images:
            grey = [preprocess(cv2.cvtColor(i, cv2.COLOR_RGB2GRAY), denoise, amount) for i in (left, right)]
            features, _ = match_and_triangulate(target.detect(grey[0]), target.detect(grey[1]), world.camera,
                                                world.rig.baseline, MatchingSettings(max_depth=2.0))
            misses += int((~features.valid).sum())
            pixel += list(np.linalg.norm(features.left[features.valid] - truth_px[features.valid], axis=1))
            depth_errors += list(np.abs(features.points[features.valid, 2] - truth_camera[features.valid, 2]))
        out[name] = error_figures(pixel, depth_errors, misses)
    detectors = [RegionOfInterestDetector(make_target(part)) for _ in range(2)]
    pixel, depth_errors, misses = [], [], 0
    for left, right in images:
        grey = [cv2.cvtColor(i, cv2.COLOR_RGB2GRAY) for i in (left, right)]
        features, _ = match_and_triangulate(detectors[0].detect(DetectionImage(grey[0])),
                                            detectors[1].detect(DetectionImage(grey[1])),
                                            world.camera, world.rig.baseline, MatchingSettings(max_depth=2.0))
        misses += int((~features.valid).sum())
        pixel += list(np.linalg.norm(features.left[features.valid] - truth_px[features.valid], axis=1))
        depth_errors += list(np.abs(features.points[features.valid, 2] - truth_camera[features.valid, 2]))
    out["none, window search"] = error_figures(pixel, depth_errors, misses)
    return out


def error_figures(pixel: list[float], depth_errors: list[float], misses: int) -> dict[str, float]:
    """RMS and max of the pixel and depth errors, and the features not matched."""
    return {"pixel_rms": float(np.sqrt(np.mean(np.square(pixel)))) if pixel else float("nan"),
            "pixel_max": float(np.max(pixel)) if pixel else float("nan"),
            "depth_rms_mm": float(np.sqrt(np.mean(np.square(depth_errors))) * 1e3) if depth_errors else float("nan"),
            "depth_max_mm": float(np.max(depth_errors) * 1e3) if depth_errors else float("nan"),
            "missed_features": misses}


def detection_ms(part: str, repeats: int) -> float:
    """Detection in both images + matching + triangulation of one 640x480 pair."""
    world = world_at_depth(part, 0.25, 0.0)
    try:
        left, right = (cv2.cvtColor(i, cv2.COLOR_RGB2GRAY) for i in world.render())
        camera, baseline = world.camera, world.rig.baseline
    finally:
        world.close()
    target = make_target(part)
    settings = MatchingSettings()
    return timed(lambda: match_and_triangulate(target.detect(left), target.detect(right), camera, baseline,
                                               settings), repeats)


def frame_ms(part: str, frames: int) -> dict[str, dict[str, float]]:
    """Raw rgb pair -> features of a part sliding at 2 cm/s, 0.25 m under the rig, noise 1 grey level: the
    version before (colour pair rectified, whole-image search), now (grey pair rectified, window search) and
    raw (window search on the raw grey pair, the points rectified: the tracker's default) on the same frames,
    alternately; median and p99 of each (ms), and the window's share of searches."""
    world = world_at_depth(part, 0.25, 1.0, PathSpec(type="linear", speed=0.02, direction=0.6, length=0.2))
    try:
        rng = np.random.default_rng(3)
        pairs = []
        for _ in range(frames):
            pairs.append(world.render(rng))
            for _ in range(8):
                world.step(np.zeros(4))
        camera, baseline = world.camera, world.rig.baseline
    finally:
        world.close()
    k = camera.matrix
    cal = CameraCalibration("c", camera.width, camera.height, k, "plumb_bob", np.zeros(5), np.eye(3),
                            np.hstack([k, np.zeros((3, 1))]))
    rectifier = StereoRectifier(cal, cal, StereoExtrinsics(np.eye(3), np.array([-baseline, 0.0, 0.0])))
    settings = MatchingSettings()
    whole = make_target(part)
    windows = [RegionOfInterestDetector(make_target(part)) for _ in range(2)]
    raw_windows = [RegionOfInterestDetector(make_target(part)) for _ in range(2)]
    points = PointRectifier(k, np.zeros(5), np.eye(3), np.hstack([k, np.zeros((3, 1))]))

    def before(left: np.ndarray, right: np.ndarray) -> int:
        rect = rectifier.rectify(left, right)
        grey = [cv2.cvtColor(i, cv2.COLOR_RGB2GRAY) for i in rect]
        return int(match_and_triangulate(whole.detect(grey[0]), whole.detect(grey[1]), camera, baseline,
                                         settings)[0].valid.sum())

    def now(left: np.ndarray, right: np.ndarray) -> int:
        grey = rectifier.rectify(cv2.cvtColor(left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(right, cv2.COLOR_RGB2GRAY))
        found = [d.detect(DetectionImage(g)) for d, g in zip(windows, grey)]
        return int(match_and_triangulate(*found, camera, baseline, settings)[0].valid.sum())

    def raw(left: np.ndarray, right: np.ndarray) -> int:
        found = [points.rectify(d.detect(DetectionImage(i, "rgb8"))) for d, i in zip(raw_windows, (left, right))]
        return int(match_and_triangulate(*found, camera, baseline, settings)[0].valid.sum())

    samples: dict[str, list[float]] = {"before": [], "now": [], "raw": []}
    matched = {"before": 0, "now": 0, "raw": 0}
    window_searches = 0
    for left, right in pairs:
        for name, function in (("before", before), ("now", now), ("raw", raw)):
            start = time.perf_counter()
            matched[name] += function(left, right)
            samples[name].append((time.perf_counter() - start) * 1e3)
        window_searches += sum(d.last_search == "window" for d in windows)
    return {name: {"median_ms": float(np.median(v)), "p99_ms": float(np.percentile(v, 99)),
                   "features_matched": matched[name], "frames": frames} for name, v in samples.items()} | \
        {"window_share": window_searches / (2.0 * frames)}


def calibration_figures() -> dict[str, float]:
    """Calibration on OpenCV's 13 sample pairs with 1-unit squares (baseline in squares)."""
    pairs = [(cv2.imread(p, cv2.IMREAD_GRAYSCALE), cv2.imread(p.replace("left", "right"), cv2.IMREAD_GRAYSCALE))
             for p in sorted(glob.glob(str(SAMPLES / "left*.jpg")))]
    result = calibrate_stereo(pairs, Board(square=1.0))
    return result.report() | {"baseline_squares": result.extrinsics.baseline}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("results/vision.json"))
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--pipeline-frames", type=int, default=150, help="frames of the before/now frame timing")
    parser.add_argument("--noise", type=float, default=3.0, help="image noise std (grey levels)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    report: dict = {"timing_ms": {"rectify_640x480_pair": rectification_ms(args.repeats)}}
    for part in ("aruco", "round_part"):
        report["timing_ms"][f"detect_match_triangulate_{part}"] = detection_ms(part, args.repeats)
    print("timing (median, one core): " + ", ".join(f"{k} {v:.2f} ms" for k, v in report["timing_ms"].items()))
    report["frame_ms"] = {}
    for part in ("aruco", "round_part"):
        figures = report["frame_ms"][part] = frame_ms(part, args.pipeline_frames)
        print(f"raw rgb pair -> features, {part}, {args.pipeline_frames} frames of a moving part: before "
              f"{figures['before']['median_ms']:.2f} ms (p99 {figures['before']['p99_ms']:.2f}), now "
              f"{figures['now']['median_ms']:.2f} ms (p99 {figures['now']['p99_ms']:.2f}), raw pair (the default) "
              f"{figures['raw']['median_ms']:.2f} ms (p99 {figures['raw']['p99_ms']:.2f}); features matched "
              f"{figures['before']['features_matched']} / {figures['now']['features_matched']} / "
              f"{figures['raw']['features_matched']}; "
              f"window searches {100 * figures['window_share']:.0f} %", flush=True)
    report["accuracy"] = {}
    print(f"accuracy vs ground truth (noise std {args.noise}, {args.frames} frames each):")
    print("  part        depth  preprocessing     px rms  px max  depth rms mm  depth max mm  missed")
    for part in ("aruco", "round_part"):
        for depth in (0.1, 0.15, 0.2, 0.3, 0.4):
            figures = accuracy(part, depth, args.noise, args.frames)
            report["accuracy"][f"{part}@{depth}"] = figures
            for name, f in figures.items():
                print(f"  {part:10s}  {depth:5.2f}  {name:16s}  {f['pixel_rms']:6.3f}  {f['pixel_max']:6.3f}"
                      f"  {f['depth_rms_mm']:12.3f}  {f['depth_max_mm']:12.3f}  {f['missed_features']:6d}", flush=True)
    report["calibration_opencv_samples"] = calibration_figures()
    c = report["calibration_opencv_samples"]
    print(f"calibration on OpenCV's samples: {c['pairs_used']} pairs, RMS left {c['left_rms_px']:.3f} / right "
          f"{c['right_rms_px']:.3f} / stereo {c['stereo_rms_px']:.3f} px, baseline {c['baseline_squares']:.3f} squares, "
          f"epipolar error after rectification RMS {c['epipolar_rms_px']:.3f} px (max {c['epipolar_max_px']:.2f})")
    write_atomically(args.json, json.dumps(report, indent=2))
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
