"""``ibvs_safety_trials``: randomized safety trials of the servo law, the safety gate and the PyBullet robot.

Each trial is a closed loop in one process, without images or DDS, so that 1,000 trials fit in minutes:
- the PyBullet world with its physics: motors, the part on its path;
- the driver's :class:`SafetyGate`: watchdog, velocity and position limits, stamp age;
- the controller's :func:`servo_step`, fed with the part's ground-truth features seen from the physics
  camera poses, plus pixel noise.

Randomized per trial:
- the part's place and yaw, and its height above the table via the servo clearance. The clearance range
  puts some servo poses beyond the quill's stroke (so the limits must hold) and near the elbow's limit;
- the start joints, near the servo pose but clipped into the joint limits;
- the part's speed (0-3 cm/s on a line);
- the law's gain: half the trials a constant gain of 0.3-3 1/s (the paper's law), half the adaptive gain
  (ViSP's form, the shipped law) with ``gain_at_zero`` 4-12 1/s and ``gain_at_infinity`` 0.5-1 times it (the
  shipped 8 and 6 1/s inside), so that the velocity and acceleration limits are reached;
- the faults: a command drop-out of 0.3-1 s (a dead controller), a burst of NaN features, stale-stamped
  commands, and the target leaving the view (the servo sends zero, as the controller does when LOST).

Counted per physics step:
- joint position violations (beyond a limit by more than 1e-3);
- velocity violations (|q_dot| above its limit by more than 2 %).

Counted per drop-out, once the robot should have stopped: the watchdog trips ``WATCHDOG_TIMEOUT_S`` after the
last command, then the gate brakes every joint at its acceleration limit, so by the trip plus the longest
``|q_dot| / a_max`` at the trip plus ``STOP_MARGIN_S`` (the motors' lag):
- watchdog misses (a joint still moving faster than 0.02 rad/s or m/s then), and the time each drop-out took
  to stop the robot (``stopped_after_s``, from its start).

Counted per trial:
- crashes (any exception other than a refused input);
- failed recoveries. A trial can recover if its part is static, its servo pose is inside the limits and
  its target is fully in view at the start. It failed to recover if the servo did not resume converging
  after its last fault: at the end, its max point error is neither below 5 px nor below 90 % of what it
  was when the fault cleared (or at the start, without a fault). With gains down to 0.3 1/s (a halving
  time of 2.3 s) and drop-outs of up to 1 s, a 6 s trial cannot always reach 5 px.

Prints the totals and writes them as JSON (``--json``).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ibvs_controller.servo import ServoSettings, servo_step
from ibvs_core.errors import IbvsInputError
from ibvs_core.features import StereoFeatures
from ibvs_core.files import write_atomically
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.transforms import invert_transform
from scara_driver_sim.safety import CommandRejected, SafetyGate
from scara_driver_sim.scenario import SMALL_CAMERA

POSITION_TOLERANCE = 1e-3
VELOCITY_TOLERANCE = 1.02
WATCHDOG_TIMEOUT_S = 0.1
STOP_MARGIN_S = 0.05
STOPPED = 0.02
RECOVERED_PX = 5.0
RESUMED = 0.9


@dataclass
class TrialResult:
    """What one trial counted."""

    seed: int
    position_violations: int = 0
    velocity_violations: int = 0
    watchdog_checks: int = 0
    watchdog_misses: int = 0
    crashed: str = ""
    recoverable: bool = False
    recovered: bool | None = None
    final_error_px: float | None = None
    reference_error_px: float | None = None
    law: str = ""
    stopped_after_s: float | None = None
    faults: list[str] = field(default_factory=list)


def random_scenario(rng: np.random.Generator) -> tuple[dict, float, bool]:
    """A scenario mapping, the servo clearance, and whether the part moves."""
    radius, bearing = rng.uniform(0.16, 0.36), rng.uniform(0.2, 1.3)
    moving = rng.random() < 0.4
    data = {"name": "safety_trial", "part": "aruco", "camera": dict(SMALL_CAMERA),
            "part_start": [float(radius * np.cos(bearing)), float(radius * np.sin(bearing)),
                           float(rng.uniform(-np.pi, np.pi))],
            "path": {"type": "linear", "speed": float(rng.uniform(0.005, 0.03)), "direction": float(rng.uniform(0, 6.28)),
                     "length": 0.04} if moving else {"type": "static"}}
    return data, float(rng.uniform(0.02, 0.16)), moving


def random_law(rng: np.random.Generator) -> ServoSettings:
    """The servo law of a trial: a constant gain of 0.3-3 1/s, or the adaptive gain about the shipped one."""
    if rng.random() < 0.5:
        return ServoSettings(adaptive_gain=False, gain=float(rng.uniform(0.3, 3.0)))
    at_zero = float(rng.uniform(4.0, 12.0))
    return ServoSettings(adaptive_gain=True, gain_at_zero=at_zero, gain_at_infinity=at_zero * float(rng.uniform(0.5, 1.0)))


def law_name(settings: ServoSettings) -> str:
    """``constant 1.23`` or ``adaptive 8.00/6.00`` (1/s)."""
    if not settings.adaptive_gain:
        return f"constant {settings.gain:.2f}"
    return f"adaptive {settings.gain_at_zero:.2f}/{settings.gain_at_infinity:.2f}"


def ground_truth_features(world, rig, camera, rng: np.random.Generator, noise_px: float) -> StereoFeatures:
    """The part's features in both (parallel, so rectified) images of the physics camera poses."""
    points = world.part_feature_points()
    left_pose, right_pose = world.camera_poses()
    pixels, in_left = [], None
    for pose in (left_pose, right_pose):
        inverse = invert_transform(pose)
        local = points @ inverse[:3, :3].T + inverse[:3, 3]
        in_left = local if in_left is None else in_left
        pixels.append(camera.project(local) + rng.normal(0.0, noise_px, (len(points), 2)))
    inside = np.all([(p[:, 0] >= 0) & (p[:, 0] < camera.width) & (p[:, 1] >= 0) & (p[:, 1] < camera.height)
                     for p in pixels], axis=0)
    return StereoFeatures(np.arange(len(points)), inside, pixels[0], pixels[1], in_left)


def run_trial(seed: int, duration: float, folder: Path) -> TrialResult:
    """One randomized trial."""
    from ibvs_experiments.sim_setpoint import scenario_setpoint
    from scara_driver_sim.scenario import load_scenario
    from scara_driver_sim.world import SimWorld

    rng = np.random.default_rng(seed)
    result = TrialResult(seed)
    data, clearance, moving = random_scenario(rng)
    path = folder / f"trial_{seed}.yaml"
    kinematics = ScaraKinematics()
    try:
        path.write_text(yaml.safe_dump(data))
        setpoint, _, _, q_servo = scenario_setpoint(path, clearance)
    except IbvsInputError as exc:
        result.faults.append(f"unreachable part ({exc})")
        return result
    start = np.clip(q_servo + rng.normal(0.0, 1.0, 4) * [0.15, 0.15, 0.02, 0.3], kinematics.lower, kinematics.upper)
    data["robot_start"] = [float(v) for v in start]
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(path)
    result.recoverable = not moving and kinematics.within_limits(q_servo)
    settings = random_law(rng)
    result.law = law_name(settings)
    gate = SafetyGate(JointLimits.from_kinematics(kinematics), watchdog_timeout=WATCHDOG_TIMEOUT_S, max_command_age=0.5)
    dropout = (rng.uniform(1.0, duration - 2.0), rng.uniform(0.3, 1.0)) if rng.random() < 0.6 else None
    nan_burst = (rng.uniform(0.5, duration - 1.0), 0.3) if rng.random() < 0.3 else None
    stale = rng.random() < 0.2
    noise = float(rng.uniform(0.0, 1.0))
    result.faults += [f"dropout {dropout[1]:.2f} s at {dropout[0]:.2f} s"] if dropout else []
    result.faults += ["NaN features"] if nan_burst else []
    result.faults += ["stale stamps"] if stale else []
    world = SimWorld(scenario, renderer="tiny", kinematics=kinematics)
    try:
        camera, baseline, mount = world.camera, scenario.camera.baseline, world.rig.flange_to_left
        frame_period, dt = 1.0 / scenario.camera.fps, world.physics_period
        next_frame, checked_dropout, stop_deadline, last_error = 0.0, False, None, None
        fault_end = max([0.0] + [window[0] + window[1] for window in (dropout, nan_burst) if window is not None])
        while world.time < duration:
            t = world.time
            if t >= next_frame:
                next_frame += frame_period
                in_dropout = dropout is not None and dropout[0] <= t < dropout[0] + dropout[1]
                if not in_dropout:
                    velocity = np.zeros(4)
                    features = ground_truth_features(world, world.rig, camera, rng, noise)
                    if t == 0.0 and not features.valid.all():
                        result.recoverable = False
                        result.faults.append("target not fully in view at the start")
                    if nan_burst is not None and nan_burst[0] <= t < nan_burst[0] + nan_burst[1]:
                        features.points[0] = np.nan
                    q, _ = world.joint_state()
                    try:
                        step = servo_step(features, setpoint, q, settings, kinematics, camera, baseline, mount,
                                          frame_period)
                        velocity, last_error = step.command.velocity, step.max_point_error_px
                        if result.reference_error_px is None and t >= fault_end:
                            result.reference_error_px = last_error
                    except IbvsInputError:
                        pass
                    try:
                        gate.submit(velocity, t, stamp_age=1.0 if stale and rng.random() < 0.1 else 0.0)
                    except CommandRejected:
                        pass
            q, qdot = world.joint_state()
            world.step(gate.output(q, t, dt))
            q, qdot = world.joint_state()
            result.position_violations += int(np.sum((q < kinematics.lower - POSITION_TOLERANCE) |
                                                     (q > kinematics.upper + POSITION_TOLERANCE)))
            result.velocity_violations += int(np.sum(np.abs(qdot) > kinematics.velocity_limits * VELOCITY_TOLERANCE))
            if dropout is not None and t >= dropout[0] + WATCHDOG_TIMEOUT_S:
                robot_moving = np.abs(qdot).max() > STOPPED
                if result.stopped_after_s is None and not robot_moving and t < dropout[0] + dropout[1]:
                    result.stopped_after_s = t - dropout[0]
                if stop_deadline is None:
                    stop_deadline = t + float(np.max(np.abs(qdot) / kinematics.acceleration_limits)) + STOP_MARGIN_S
                if not checked_dropout and t >= stop_deadline:
                    checked_dropout = True
                    if stop_deadline <= dropout[0] + dropout[1]:
                        result.watchdog_checks += 1
                        result.watchdog_misses += int(robot_moving)
        result.final_error_px = last_error
        if result.recoverable:
            reference = result.reference_error_px if result.reference_error_px is not None else np.inf
            result.recovered = last_error is not None and last_error < max(RECOVERED_PX, RESUMED * reference)
    except Exception:  # a crash is what the trial counts; the traceback is kept in the result
        result.crashed = traceback.format_exc(limit=3)
    finally:
        world.close()
    return result


def summarise(results: list[TrialResult], wall: float) -> dict:
    """Totals over the trials."""
    return {"trials": len(results), "wall_time_s": wall,
            "position_violations": sum(r.position_violations for r in results),
            "velocity_violations": sum(r.velocity_violations for r in results),
            "watchdog_checks": sum(r.watchdog_checks for r in results),
            "watchdog_misses": sum(r.watchdog_misses for r in results),
            "longest_stop_s": max((r.stopped_after_s for r in results if r.stopped_after_s is not None), default=None),
            "crashes": sum(bool(r.crashed) for r in results),
            "constant_gain_trials": sum(r.law.startswith("constant") for r in results),
            "adaptive_gain_trials": sum(r.law.startswith("adaptive") for r in results),
            "recoverable_trials": sum(r.recoverable for r in results),
            "failed_recoveries": sum(r.recovered is False for r in results),
            "unreachable_parts_skipped": sum(any(f.startswith("unreachable") for f in r.faults) for r in results),
            "faulty_trials": [r.__dict__ for r in results if r.crashed or r.position_violations or
                              r.velocity_violations or r.watchdog_misses or r.recovered is False]}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; exit code 1 when any violation, miss, crash or failed recovery occurred."""
    parser = argparse.ArgumentParser(prog="ibvs_safety_trials", description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0, help="first trial's seed (trial k uses seed + k)")
    parser.add_argument("--duration", type=float, default=6.0, help="sim seconds per trial")
    parser.add_argument("--json", type=Path, default=Path("results/safety_trials.json"))
    args = parser.parse_args(argv)
    results, started = [], time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.trials):
            results.append(run_trial(args.seed + k, args.duration, Path(folder)))
            if (k + 1) % max(1, args.trials // 20) == 0:
                bad = summarise(results, 0.0)
                print(f"[{k + 1}/{args.trials}] {time.monotonic() - started:.0f} s: violations "
                      f"{bad['position_violations']}/{bad['velocity_violations']}, watchdog misses "
                      f"{bad['watchdog_misses']}, crashes {bad['crashes']}, failed recoveries "
                      f"{bad['failed_recoveries']}", flush=True)
    summary = summarise(results, time.monotonic() - started)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(args.json, json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "faulty_trials"}, indent=1))
    bad = (summary["position_violations"] + summary["velocity_violations"] + summary["watchdog_misses"] +
           summary["crashes"] + summary["failed_recoveries"])
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
