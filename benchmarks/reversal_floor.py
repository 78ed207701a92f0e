"""How low any estimator can take the tracking error on the shipped line, whose part reverses at once.

A model of the loop, no ROS: the SCARA carries the camera rig over the table; frames come at ``--frame-rate``
(their phase against the part's reversals drawn per seed) and each measures the part's position (white noise
of ``--noise``, which the estimators are told, as the pipeline tells them the noise from the pixels); the
command computed from a frame acts ``--horizon`` later and is the estimated part velocity plus the gain times
the predicted error at that time (the controller's law with feedforward and latency compensation, reduced to
the table plane). The command becomes joint velocities through the arm's Jacobian (the yaw held), reached
from the last ones within the joint acceleration limits as the controller shapes them
(``JointLimits.limit_acceleration``; ``--acceleration-scale`` scales the limits, 0 lifts them). The arm starts
at the scenario's servo pose. The error is the part-to-rig offset at each frame, in pixels of a camera of
``--focal-px`` (the simulator's 640x480 one by default) at the set-point depth. Besides the estimators it
runs two oracles that know the part's true path: one takes the true velocity at the frame (not causal: at the
first frame after a reversal no measurement has seen the new velocity yet; the floor of this law on this
arm), one the true velocity a frame late (what two noise-free measurements after the reversal give). Prints
tracking RMS per estimator (median over seeds; all frames after the first second, those of the half second
after each reversal, and the others) and writes JSON.

    python benchmarks/reversal_floor.py [--seeds 3] [--json results/reversal_floor.json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from ibvs_core.files import write_atomically
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_experiments.table1 import scenario_path
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.stereo_rig import default_mount
from scara_driver_sim.scenario import CameraSpec, PartTrajectory, load_scenario
from target_predictor.estimators import ESTIMATORS, EstimatorSettings, make_estimator

SUBSTEPS = 32
SETPOINT_DEPTH = 0.273  # m, the shipped set-points' marker depth
CLEARANCE = 0.12  # m, ibvs_pick_place's servo height above the grasp
REVERSAL_WINDOW_S = 0.5  # s after a reversal counted as its transient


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


class ArmCarriedRig:
    """The rig's centre over the table, moved by the SCARA's shoulder, elbow and wrist at a commanded table
    velocity (the yaw held), the joint velocities' change per command bounded by the acceleration limits."""

    def __init__(self, q: np.ndarray, acceleration_scale: float) -> None:
        self.kinematics = ScaraKinematics()
        self.q, self.qdot = np.array(q, dtype=float), np.zeros(4)
        limits = JointLimits.from_kinematics(self.kinematics)
        self.limits = None if acceleration_scale <= 0.0 else dataclasses.replace(
            limits, acceleration=limits.acceleration * acceleration_scale)
        self.rig_offset = default_mount()[:, 3]

    def position(self) -> np.ndarray:
        return (self.kinematics.forward(self.q) @ self.rig_offset)[:2]

    def velocity(self) -> np.ndarray:
        return (self.kinematics.jacobian(self.q) @ self.qdot)[:2]

    def command(self, table_velocity: np.ndarray, period: float) -> None:
        """Joint velocities for ``table_velocity`` of the rig (wrist turning the yaw back), within the limits."""
        wanted = self.kinematics.planar_joint_velocities(self.q, np.array([*table_velocity, 0.0]))
        if self.limits is not None:
            wanted, _ = self.limits.limit_acceleration(wanted, self.qdot, period)
        self.qdot = wanted

    def move(self, dt: float) -> None:
        self.q = self.q + self.qdot * dt


def tracking_errors_px(estimator, path: PartTrajectory, q_servo: np.ndarray, args: argparse.Namespace,
                       seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Frame times (s) and the part-to-rig offset (px) at each frame."""
    rng = np.random.default_rng(seed)
    pixels_per_metre = args.focal_px / SETPOINT_DEPTH
    period, dt = 1.0 / args.frame_rate, 1.0 / (args.frame_rate * SUBSTEPS)
    phase = rng.uniform(0.0, period)
    rig = ArmCarriedRig(q_servo, args.acceleration_scale)
    pending: list[tuple[float, np.ndarray]] = []
    times, errors = [], []
    for frame in range(int(args.duration * args.frame_rate)):
        t = phase + frame * period
        truth = np.array(path.pose(t)[:2])
        times.append(t)
        errors.append(np.linalg.norm(truth - rig.position()) * pixels_per_metre)
        estimator.update(t, truth + rng.normal(0.0, args.noise, 2))
        position, part_velocity = estimator.predict(t + args.horizon)
        rig_then = rig.position() + rig.velocity() * args.horizon
        pending.append((t + args.horizon, part_velocity + args.gain * (position - rig_then)))
        for k in range(SUBSTEPS):
            if pending and pending[0][0] <= t + k * dt:
                rig.command(pending.pop(0)[1], period)
            rig.move(dt)
    return np.array(times), np.array(errors)


def reversal_times(path: PartTrajectory, duration: float, step: float = 1e-3) -> np.ndarray:
    """Instants (s) at which the part's velocity turns by more than 90 degrees within ``step``."""
    t = np.arange(0.0, duration + step, step)
    velocity = np.diff(np.array([path.pose(x)[:2] for x in t]), axis=0)
    turned = np.einsum("ij,ij->i", velocity[1:], velocity[:-1]) < 0.0
    return t[1:-1][turned]


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else float("nan")


def tracking_figures(estimator, path: PartTrajectory, q_servo: np.ndarray, args: argparse.Namespace,
                     seed: int) -> dict[str, float]:
    """Tracking RMS (px) over the frames after the first second: all of them, those within
    ``REVERSAL_WINDOW_S`` after a reversal, and the others."""
    times, errors = tracking_errors_px(estimator, path, q_servo, args, seed)
    kept = times >= 1.0
    since = times[:, None] - reversal_times(path, args.duration)[None, :]
    near = ((since >= 0.0) & (since < REVERSAL_WINDOW_S)).any(axis=1)
    return {"all": rms(errors[kept]), "after_reversal": rms(errors[kept & near]),
            "elsewhere": rms(errors[kept & ~near])}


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
    parser.add_argument("--acceleration-scale", type=float, default=1.0,
                        help="factor on the SCARA's joint acceleration limits (0: no limit)")
    parser.add_argument("--json", type=Path, default=Path("results/reversal_floor.json"))
    args = parser.parse_args(argv)
    scenario = scenario_path("linear")
    path = PartTrajectory(load_scenario(scenario))
    *_, q_servo = scenario_setpoint(scenario, CLEARANCE)
    settings = EstimatorSettings(measurement_std=args.noise)
    candidates = {"oracle, velocity at the frame": lambda: Oracle(path, 0),
                  "oracle, velocity a frame late": lambda: Oracle(path, 1),
                  **{name: (lambda name=name: make_estimator(name, settings)) for name in ESTIMATORS}}
    results = {}
    print(f"  {'':32s} {'all':>8s} {'0.5 s after a reversal':>24s} {'elsewhere':>10s}  (px, median of seeds)")
    for label, make in candidates.items():
        runs = [tracking_figures(make(), path, q_servo, args, seed) for seed in range(args.seeds)]
        values = [run["all"] for run in runs]
        results[label] = {"median_px": float(np.median(values)), "values_px": values,
                          **{f"{part}_median_px": float(np.median([run[part] for run in runs]))
                             for part in ("after_reversal", "elsewhere")}}
        row = results[label]
        print(f"  {label:32s} {row['median_px']:5.2f} ({min(values):.2f}-{max(values):.2f})"
              f" {row['after_reversal_median_px']:14.2f} {row['elsewhere_median_px']:16.2f}", flush=True)
    write_atomically(args.json, json.dumps({"settings": {k: str(v) if isinstance(v, Path) else v
                                                         for k, v in vars(args).items()}, "results": results},
                                           indent=1))
    print(f"reversal_floor: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
