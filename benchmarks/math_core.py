"""Benchmark of the math core: time per control-law step, and the kinematic closed loop mono vs stereo.

Prints the figures and writes them as JSON (default results/math_core.json). One core, no ROS.
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from ibvs_controller.control_law import IbvsControlLaw
from ibvs_controller.interaction import stack_features
from ibvs_controller.kinematic_loop import camera_points, interaction_for, observe, run_kinematic_loop, table_square
from ibvs_controller.total_jacobian import total_jacobian
from ibvs_core.files import write_atomically
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.stereo_rig import StereoRig

KIN = ScaraKinematics()
Q_GOAL = np.array([0.3, 1.2, 0.1, 0.2])
Q_START = Q_GOAL + np.array([0.15, -0.2, -0.05, 0.3])


def time_control_step(mode: str, rig: StereoRig, iterations: int) -> dict[str, float]:
    """Median / p99 wall time of one step: interaction matrix + J_T + law with limits (4 points)."""
    points = table_square(KIN, rig, Q_GOAL)
    left, right = observe(points, KIN, rig, Q_START)
    depth = camera_points(points, KIN, Q_START, rig.flange_to_left)[:, 2]
    goal = stack_features(*observe(points, KIN, rig, Q_GOAL), mode)
    error = stack_features(left, right, mode) - goal
    law = IbvsControlLaw(JointLimits.from_kinematics(KIN), gain=1.0)
    samples = np.empty(iterations)
    for i in range(iterations):
        start = time.perf_counter()
        jac = total_jacobian(interaction_for(mode, rig, left, right, depth), KIN, Q_START, rig.flange_to_left)
        law.joint_velocity(jac, error, Q_START, 1.0 / 30.0)
        samples[i] = time.perf_counter() - start
    return {"median_us": float(np.median(samples) * 1e6), "p99_us": float(np.percentile(samples, 99) * 1e6)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5000)
    parser.add_argument("--json", type=Path, default=Path("results/math_core.json"))
    args = parser.parse_args()
    parallel, verged = StereoRig(), StereoRig(verge_angle=np.deg2rad(10.0))
    report = {"machine": platform.processor() or platform.machine(), "control_step": {}, "kinematic_loop": {}}
    print("control-law step (interaction matrix + J_T + limited law, 4 points):")
    for label, mode, rig in (("mono", "mono", parallel), ("stereo_parallel", "stereo", parallel),
                             ("stereo_verged_10deg", "stereo", verged)):
        figures = time_control_step(mode, rig, args.iterations)
        report["control_step"][label] = figures
        print(f"  {label:22s} median {figures['median_us']:7.1f} us   p99 {figures['p99_us']:7.1f} us")
    print("kinematic closed loop, 30 Hz, gain 1.0, displaced start, tolerance 0.5 px:")
    for label, mode, rig, depth in (("mono_desired_depth", "mono", parallel, "desired"),
                                    ("mono_current_depth", "mono", parallel, "current"),
                                    ("stereo_parallel", "stereo", parallel, "desired"),
                                    ("stereo_verged_10deg", "stereo", verged, "desired")):
        result = run_kinematic_loop(table_square(KIN, rig, Q_GOAL), Q_START, Q_GOAL, mode, rig=rig, mono_depth=depth)
        figures = {"converged": result.converged, "convergence_time_s": result.convergence_time,
                   "initial_error_px": result.errors_px[0], "final_error_px": result.final_error_px,
                   "max_velocity_ratio": result.max_velocity_ratio}
        report["kinematic_loop"][label] = figures
        print(f"  {label:22s} converged={result.converged} in {result.convergence_time:5.2f} s, "
              f"error {result.errors_px[0]:6.1f} -> {result.final_error_px:.3f} px")
    write_atomically(args.json, json.dumps(report, indent=2))
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
