"""How low any estimator can take the tracking error on the shipped line, whose part reverses at once.

A model of the loop, no ROS: the camera moves over the table at the commanded velocity; frames come at
``--frame-rate`` and each measures the part's position (white noise); the command computed from a frame acts
``--horizon`` later and is the estimated part velocity plus the gain times the predicted error at that time
(the controller's law with feedforward and latency compensation, reduced to the table plane), its change
bounded by ``--acceleration-limit``. The error is the part-to-camera offset at each frame, in pixels of a
camera of ``--focal-px`` (the simulator's 640x480 one by default) at the set-point depth. Besides the
estimators it runs two oracles that know the part's true path: one takes the true velocity at the frame (not
causal: at the first frame after a reversal no measurement has seen the new velocity yet), one the true
velocity a frame late (what two measurements after the reversal give: the best a causal estimator can do
without knowing the path). Prints tracking RMS per estimator (median over seeds) and writes JSON.

    python benchmarks/reversal_floor.py [--seeds 3] [--json results/reversal_floor.json]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ibvs_core.files import write_atomically
from ibvs_experiments.table1 import scenario_path
from scara_driver_sim.scenario import CameraSpec, PartTrajectory, load_scenario
from target_predictor.estimators import ESTIMATORS, make_estimator

SUBSTEPS = 32
SETPOINT_DEPTH = 0.273  # m, the shipped set-points' marker depth


class Oracle:
    """The part's true position at the last frame and its true velocity ``lag`` frames before it."""

    def __init__(self, path: PartTrajectory, lag: int) -> None:
        self.path, self.lag, self.frames = path, lag, []

    def velocity(self, t: float) -> np.ndarray:
        before, after = max(t - 1e-5, 0.0), t + 1e-5
        return (self.position(after) - self.position(before)) / (after - before)

    def position(self, t: float) -> np.ndarray:
        return np.array(self.path.pose(t)[:2])

    def update(self, t: float, measurement: np.ndarray) -> None:
        self.frames.append(t)

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        last = self.frames[-1]
        velocity = self.velocity(self.frames[max(len(self.frames) - 1 - self.lag, 0)])
        return self.position(last) + velocity * (t - last), velocity


def tracking_rms_px(estimator, path: PartTrajectory, args: argparse.Namespace, seed: int) -> float:
    """RMS (px) of the part-to-camera offset at the frames after the first second."""
    rng = np.random.default_rng(seed)
    pixels_per_metre = args.focal_px / SETPOINT_DEPTH
    period, dt = 1.0 / args.frame_rate, 1.0 / (args.frame_rate * SUBSTEPS)
    camera, velocity = np.array(path.pose(0.0)[:2]), np.zeros(2)
    pending: list[tuple[float, np.ndarray]] = []
    errors = []
    for frame in range(int(args.duration * args.frame_rate)):
        t = frame * period
        truth = np.array(path.pose(t)[:2])
        errors.append(np.linalg.norm(truth - camera) * pixels_per_metre)
        estimator.update(t, truth + rng.normal(0.0, args.noise, 2))
        position, part_velocity = estimator.predict(t + args.horizon)
        camera_then = camera + velocity * args.horizon
        pending.append((t + args.horizon, part_velocity + args.gain * (position - camera_then)))
        for k in range(SUBSTEPS):
            now = t + k * dt
            if pending and pending[0][0] <= now:
                goal = pending.pop(0)[1]
                velocity = velocity + _bounded(goal - velocity, args.acceleration_limit * period)
            camera = camera + velocity * dt
    return float(np.sqrt(np.mean(np.square(errors[int(args.frame_rate):]))))


def _bounded(change: np.ndarray, largest: float) -> np.ndarray:
    """``change`` scaled down to a norm of ``largest`` (no bound when ``largest`` <= 0)."""
    norm = float(np.linalg.norm(change))
    return change if largest <= 0.0 or norm <= largest else change * (largest / norm)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0, help="s")
    parser.add_argument("--frame-rate", type=float, default=30.0, help="Hz")
    parser.add_argument("--gain", type=float, default=8.0, help="lambda (1/s), the controller's gain_at_zero")
    parser.add_argument("--horizon", type=float, default=0.013,
                        help="s from the image to the command's action (lockstep 640x480: ~10 ms + the driver's)")
    parser.add_argument("--noise", type=float, default=0.0002,
                        help="m per axis (0.46 px per coordinate at the set-point depth)")
    parser.add_argument("--focal-px", type=float, default=CameraSpec().fx,
                        help="the camera's focal length in pixels (default: the simulator's 640x480 camera)")
    parser.add_argument("--acceleration-limit", type=float, default=0.0, help="m/s^2 of the camera (0: none)")
    parser.add_argument("--json", type=Path, default=Path("results/reversal_floor.json"))
    args = parser.parse_args(argv)
    path = PartTrajectory(load_scenario(scenario_path("linear")))
    candidates = {"oracle, velocity at the frame": lambda: Oracle(path, 0),
                  "oracle, velocity a frame late": lambda: Oracle(path, 1),
                  **{name: (lambda name=name: make_estimator(name)) for name in ESTIMATORS}}
    results = {}
    for label, make in candidates.items():
        values = [tracking_rms_px(make(), path, args, seed) for seed in range(args.seeds)]
        results[label] = {"median_px": float(np.median(values)), "values_px": values}
        print(f"  {label:32s} {np.median(values):5.2f} px  ({min(values):.2f}-{max(values):.2f})", flush=True)
    write_atomically(args.json, json.dumps({"settings": {k: str(v) if isinstance(v, Path) else v
                                                         for k, v in vars(args).items()}, "results": results},
                                           indent=1))
    print(f"reversal_floor: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
