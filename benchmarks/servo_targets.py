"""The fast-servo targets: static convergence, tracking, a fast verged figure-eight and the moving-part pick.

Every figure is a median (and min-max) over seeds of trials through the real node graph
(``ibvs_pick_place``, separate processes), each seed drawing the scenario's image noise and, for a moving
part, the point of its cycle at which the part arrives (``path.phase``). Groups (``--group``, repeatable):

- ``static``: stereo, static ArUco part from the Table 1 start, ``--task track`` for 4 s: settling time to
  1.0 px held 0.5 s, of the mean point error and of the max point error (with image noise the max of
  eight corner coordinates jitters up to ~1.2 px at rest), overshoot, and the first servo step's time after
  the enable (lockstep 640x480 and realtime 320x240);
- ``tracking``: the circle, figure-eight and line with the EKF, the CA filter and the IMM: tracking RMS of the
  measured features and from ground truth, and the measurement error (lockstep 640x480; realtime 320x240 with
  the IMM or ``--realtime-estimator``, the circle also without the latency compensation, to compare);
- ``verged``: the figure-eight at 4 cm/s with a 5 deg verged rig (lockstep 640x480);
- ``pick``: the pick and place of the part on the conveyor, circle, line, figure-eight and random walk,
  ArUco and round part (320x240, lockstep and realtime, EKF or ``--pick-estimator``): success rate (ground
  truth: placed within 2 mm and 2 deg, no joint limit), grasp time (enable -> part held) and the tool-to-part
  misalignment at the grip.

Lockstep trials run ``--workers`` at a time (their figures do not depend on the load); realtime ones one at a
time, after them (``--time-mode`` runs only one kind: the realtime ones want an otherwise idle machine).
Prints a table per group and writes ``OUT/servo_targets.json``.

    python benchmarks/servo_targets.py --out results/servo_targets [--seeds 5] [--pick-seeds 10] [--group pick]
        [--pick-scenario NAME ...] [--pick-estimator ekf|ca|...] [--predictor-param NAME:=VALUE ...]
        [--tracking-scenario NAME ...] [--tracking-estimator NAME ...] [--realtime-estimator NAME ...]
        [--supersampling K] [--realtime-priority P]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ibvs_common.ros_env import LARGEST_DOMAIN_ID, ros_environment
from ibvs_controller.setpoint import load_setpoint
from ibvs_core.files import write_atomically
from ibvs_experiments.pick_and_place import four_floats
from ibvs_experiments.table1 import scenario_path, trial_scenario
from ibvs_experiments.trial_metrics import (
    ground_truth_figures,
    json_ready,
    overshoot_fraction,
    series_errors,
    settling_time,
    tracking_figures,
)
from scara_driver_sim.scenario import PathSpec
from target_predictor.estimators import ESTIMATORS

GROUPS = ("static", "tracking", "verged", "pick")
PICK_SCENARIOS = ("conveyor", "conveyor_arrival", "circular", "linear", "figure_eight", "random_walk",
                  "round_part_circular", "round_part_linear", "round_part_figure_eight", "round_part_random_walk",
                  "static_round_part")
TRACKING_SCENARIOS = ("circular", "figure_eight", "linear")
TRACKING_ESTIMATORS = ("ekf", "ca", "imm")
CONVEYOR_PHASE_FRACTION = 0.3
VERGED_ROW_TOLERANCE_PX = 3.0
REALTIME_ESTIMATOR = "imm"
PLACEMENT_TOLERANCE_MM = 2.0  # the runner's --tolerance-mm: a pick succeeds when the part ends this close to the fixture


@dataclass
class Trial:
    """One ``ibvs_pick_place`` run and what it is for."""

    group: str
    label: str
    scenario: str
    seed: int
    arguments: list[str]
    realtime: bool = False
    result: dict = field(default_factory=dict)


def seeded_scenario(name: str, seed: int, folder: Path) -> Path:
    """The shipped scenario with this seed: its image noise, and (moving part) its phase drawn from the seed."""
    data = trial_scenario(scenario_path(name), seed, None, None)
    path = PathSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.get("path", {}).items()})
    period = path.period()
    if period is not None:
        fraction = CONVEYOR_PHASE_FRACTION if path.type == "conveyor" else 1.0
        data["path"] = {**data["path"], "phase": float(np.random.default_rng(1000 + seed).uniform(0.0, fraction * period))}
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{name}.yaml"
    write_atomically(target, yaml.safe_dump(data, sort_keys=False))
    return target


def plan(args: argparse.Namespace) -> list[Trial]:
    """The trials of the groups asked for, each with the settings of ``--predictor-param`` and the like."""
    trials: list[Trial] = []
    tuned, settings = tuned_settings(args)
    shown = f" ({settings})" if settings else ""
    seeds, pick_seeds = range(args.seeds), range(args.pick_seeds)
    if "static" in args.group:
        for seed in seeds:
            trials.append(Trial("static", f"lockstep 640x480{shown}", "static_aruco", seed,
                                ["--task", "track", "--duration", "4", *tuned]))
            trials.append(Trial("static", f"realtime 320x240{shown}", "static_aruco", seed,
                                ["--task", "track", "--duration", "4", "--small", "--time-mode", "realtime", *tuned],
                                True))
    if "tracking" in args.group:
        realtime = args.realtime_estimator or [REALTIME_ESTIMATOR]
        for name in args.tracking_scenario or TRACKING_SCENARIOS:
            for estimator in args.tracking_estimator or TRACKING_ESTIMATORS:
                for seed in seeds:
                    trials.append(Trial("tracking", f"{name} {estimator} lockstep 640x480{shown}", name, seed,
                                        ["--task", "track", "--duration", "10", "--estimator", estimator, *tuned]))
            for estimator in realtime:
                for seed in seeds:
                    trials.append(Trial("tracking", f"{name} {estimator} realtime 320x240{shown}", name, seed,
                                        ["--task", "track", "--duration", "10", "--estimator", estimator, "--small",
                                         "--time-mode", "realtime", *tuned], True))
        for seed in seeds:
            trials.append(Trial("tracking", f"circular {realtime[0]} realtime 320x240, no latency compensation{shown}",
                                "circular", seed, ["--task", "track", "--duration", "10", "--estimator", realtime[0],
                                                   "--small", "--time-mode", "realtime", "--no-latency-compensation",
                                                   *tuned], True))
    if "verged" in args.group:
        for estimator in args.tracking_estimator or TRACKING_ESTIMATORS:
            for seed in seeds:
                trials.append(Trial("verged", f"figure-eight 4 cm/s, 5 deg verged, {estimator}, lockstep 640x480{shown}",
                                    "figure_eight_fast_verged", seed,
                                    ["--task", "track", "--duration", "10", "--estimator", estimator,
                                     "--row-tolerance", str(VERGED_ROW_TOLERANCE_PX), *tuned]))
    if "pick" in args.group:
        for seed in pick_seeds:
            for name in args.pick_scenario or PICK_SCENARIOS:
                estimator = "none" if name.startswith("static") else args.pick_estimator
                label = f"{name} ({estimator}{' ' + settings if settings else ''})"
                pick = ["--small", "--estimator", estimator, "--timeout", "40", *tuned]
                trials.append(Trial("pick", label, name, seed, pick))
                trials.append(Trial("pick", f"{label} realtime", name, seed, [*pick, "--time-mode", "realtime"], True))
        # seeds outermost: an interrupted run (--report-only) still covers every scenario
    if args.realtime_priority:
        for trial in (t for t in trials if t.realtime):
            trial.label += f", SCHED_FIFO {args.realtime_priority}"
            trial.arguments += ["--realtime-priority", str(args.realtime_priority)]
    return trials


def tuned_settings(args: argparse.Namespace) -> tuple[list[str], str]:
    """The trials' extra runner arguments (predictor and controller parameters, joint limits) and how
    their label shows them."""
    limits = {name: ",".join(f"{v:g}" for v in values) for name, values in
              (("joint-velocity-limits", args.joint_velocity_limits),
               ("joint-acceleration-limits", args.joint_acceleration_limits)) if values is not None}
    arguments = [f"--predictor-param={setting}" for setting in args.predictor_param or ()]
    arguments += [f"--controller-param={setting}" for setting in args.controller_param or ()]
    arguments += [f"--{name}={values}" for name, values in limits.items()]
    shown = [setting.replace(":=", "=") for setting in (*(args.predictor_param or ()), *(args.controller_param or ()))]
    shown += [f"{name.split('-')[1]} limits {values}" for name, values in limits.items()]
    return arguments, " ".join(shown)


def trial_folder(trial: Trial, out: Path) -> Path:
    """Where a trial's files go."""
    name = trial.label.replace(" ", "_").replace(",", "").replace("/", "_per_")
    return out / "runs" / trial.group / name / f"seed_{trial.seed}"


def run(trial: Trial, index: int, out: Path, domains: range, renderer: str, supersampling: int | None) -> Trial:
    """Run one trial in its own folder and ROS domain; fill in its figures."""
    folder = trial_folder(trial, out)
    scenario = seeded_scenario(trial.scenario, trial.seed, folder)
    env = {**os.environ, **ros_environment(domain_id=domains[index % len(domains)], log_dir=folder / "ros_log")}
    started = time.monotonic()
    sampling = ["--supersampling", str(supersampling)] if supersampling else []
    subprocess.run([sys.executable, "-m", "ibvs_experiments.pick_and_place", "--scenario", str(scenario),
                    "--renderer", renderer, *sampling, "--out", str(folder), *trial.arguments], env=env,
                   capture_output=True, text=True, timeout=1200)
    report_file = folder / "report.json"
    report = json.loads(report_file.read_text()) if report_file.is_file() else {"success": False, "error": "no report"}
    trial.result = figures(trial, report, folder) | {"wall_s": time.monotonic() - started}
    print(f"  {trial.group:8s} {trial.label:45s} seed {trial.seed}: "
          + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in trial.result.items()
                      if k in ("success", "settling_s", "overshoot_pct", "tracking_rms_px", "tracking_rms_true_px",
                               "grasp_s", "misalignment_mm")),
          flush=True)
    return trial


def figures(trial: Trial, report: dict, folder: Path) -> dict:
    """The figures of the trial's group from its report."""
    series = report.get("series", {})
    if trial.group == "pick":
        return {"success": bool(report.get("success")), "grasp_s": report.get("grasp_time_s"),
                "attempts": report.get("grasp_attempts"), "misalignment_mm": report.get("grasp_misalignment_mm"),
                "placement_mm": report.get("placement_error_mm"), "placement_deg": report.get("placement_yaw_error_deg"),
                "placements": report.get("placements"),
                "cycle_s": next((t for t, state in series.get("states", []) if state.startswith("IDLE:done")), None),
                "first_placement_mm": report.get("first_placement_error_mm", report.get("placement_error_mm")),
                "final_state": report.get("final_state"), "joint_limit_violations": report.get("joint_limit_violations")}
    setpoint = load_setpoint(folder / "setpoint.yaml")
    times, max_errors, mean_errors = series_errors(series, setpoint.left, setpoint.right, report.get("mode", "stereo"))
    if trial.group == "static":
        settled = settling_time(times, mean_errors, 1.0) if times.size else None
        settled_max = settling_time(times, max_errors, 1.0) if times.size else None
        overshoot = None
        pixels = series.get("feature_pixels")
        if pixels:
            goal = np.hstack([setpoint.left, setpoint.right])
            errors = np.array([(np.array(p, float) - goal).ravel() for p in pixels])
            errors = errors[np.isfinite(errors).all(axis=1)]
            overshoot = 100.0 * overshoot_fraction(errors) if len(errors) else None
        return {"success": settled is not None and report.get("joint_limit_violations") == 0, "settling_s": settled,
                "settling_max_s": settled_max, "overshoot_pct": overshoot, "first_step_s": report.get("first_step_s"),
                "real_time_factor": report.get("real_time_factor"),
                "joint_limit_violations": report.get("joint_limit_violations")}
    tracking = tracking_figures(times, max_errors, mean_errors, 1.5) if times.size else None
    rms = None if tracking is None else tracking.tracking_rms_px
    convergence = None if tracking is None else tracking.convergence_time_s
    truth = {}
    if "true_feature_pixels" in series:
        truth = ground_truth_figures(series["t"], series["true_feature_pixels"], series["feature_pixels"],
                                     setpoint.left, setpoint.right, report.get("mode", "stereo"), convergence)
    return {"success": rms is not None and report.get("joint_limit_violations") == 0, "tracking_rms_px": rms,
            **truth, "convergence_s": convergence, "real_time_factor": report.get("real_time_factor"),
            "joint_limit_violations": report.get("joint_limit_violations")}


def _stat(values: list) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    return f"{np.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def summary(trials: list[Trial]) -> dict:
    """Per group and label: the medians, spreads and success counts."""
    table: dict = {}
    for trial in trials:
        table.setdefault(trial.group, {}).setdefault(trial.label, []).append(trial.result)
    result = {}
    for group, labels in table.items():
        result[group] = {}
        print(f"\n{group}")
        for label, results in labels.items():
            keys = [k for k in ("settling_s", "settling_max_s", "overshoot_pct", "first_step_s", "tracking_rms_px",
                                "tracking_rms_true_px", "measurement_error_rms_px", "measurement_bias_px", "convergence_s",
                                "grasp_s", "attempts", "misalignment_mm", "first_placement_mm", "placement_mm", "placement_deg",
                                "placements", "cycle_s", "real_time_factor") if k in results[0]]
            cell = {k: _stat([r.get(k) for r in results]) for k in keys}
            cell["successes"] = f"{sum(bool(r.get('success')) for r in results)}/{len(results)}"
            if "first_placement_mm" in results[0]:
                first = sum((r.get("first_placement_mm") or 1e9) <= PLACEMENT_TOLERANCE_MM for r in results)
                cell["first_placements_within_tolerance"] = f"{first}/{len(results)}"
            cell["joint_limit_violations"] = sum(r.get("joint_limit_violations") or 0 for r in results)
            result[group][label] = cell
            print(f"  {label:45s} " + ", ".join(f"{k} {v}" for k, v in cell.items()))
    return result


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--group", action="append", choices=GROUPS, help="repeatable; default: all")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--pick-seeds", type=int, default=10)
    parser.add_argument("--pick-scenario", action="append", choices=PICK_SCENARIOS,
                        help="repeatable; default: every pick scenario")
    parser.add_argument("--pick-estimator", choices=ESTIMATORS, default="ekf",
                        help="the moving parts' estimator (the issue's pick runs with the EKF)")
    parser.add_argument("--predictor-param", action="append", metavar="NAME:=VALUE",
                        help="a target_predictor parameter for every trial (repeatable)")
    parser.add_argument("--controller-param", action="append", metavar="NAME:=VALUE",
                        help="an ibvs_controller parameter for every trial (repeatable)")
    parser.add_argument("--joint-velocity-limits", type=four_floats, metavar="S,E,Q,W", default=None,
                        help="the robot's joint speed limits of every trial (rad/s; quill m/s)")
    parser.add_argument("--joint-acceleration-limits", type=four_floats, metavar="S,E,Q,W", default=None,
                        help="the robot's joint acceleration limits of every trial (rad/s^2; quill m/s^2)")
    parser.add_argument("--tracking-scenario", action="append", choices=TRACKING_SCENARIOS,
                        help="repeatable; default: all of them")
    parser.add_argument("--tracking-estimator", action="append", choices=ESTIMATORS,
                        help="estimators of the tracking and verged groups (repeatable; default: ekf, ca, imm)")
    parser.add_argument("--realtime-estimator", action="append", choices=ESTIMATORS,
                        help=f"estimators of the realtime tracking trials (repeatable; default: {REALTIME_ESTIMATOR})")
    parser.add_argument("--workers", type=int, default=2, help="lockstep trials at a time")
    parser.add_argument("--time-mode", choices=("all", "lockstep", "realtime"), default="all",
                        help="only the lockstep or only the realtime trials of the groups")
    parser.add_argument("--realtime-priority", type=int, default=0, metavar="P",
                        help="the realtime trials' nodes run under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE)")
    parser.add_argument("--domain-base", type=int, default=120)
    parser.add_argument("--domain-count", type=int, default=100,
                        help="ROS domain ids base .. base + count - 1, one per trial in turn (away from the tests' 1..101)")
    parser.add_argument("--renderer", choices=("tiny", "egl"), default="tiny")
    parser.add_argument("--supersampling", type=int, choices=(1, 2, 3, 4), default=None,
                        help="every trial's camera renders each pixel from K x K samples (slower)")
    parser.add_argument("--report-only", action="store_true",
                        help="no trials: the figures of the trials already in OUT/runs (e.g. of an interrupted run)")
    parser.add_argument("--resume", action="store_true",
                        help="run only the trials that have no report in OUT/runs yet (an interrupted run goes on)")
    parser.add_argument("--out", type=Path, default=Path("results/servo_targets"))
    args = parser.parse_args(argv)
    if not 0 <= args.domain_base <= LARGEST_DOMAIN_ID or args.domain_count < 1:
        parser.error(f"--domain-base must be in 0..{LARGEST_DOMAIN_ID} and --domain-count >= 1")
    args.group = args.group or list(GROUPS)
    trials = [t for t in plan(args) if args.time_mode == "all" or t.realtime == (args.time_mode == "realtime")]
    lockstep = [t for t in trials if not t.realtime]
    realtime = [t for t in trials if t.realtime]
    done = [t for t in trials if (trial_folder(t, args.out) / "report.json").is_file()] \
        if args.report_only or args.resume else []
    for trial in done:
        folder = trial_folder(trial, args.out)
        trial.result = figures(trial, json.loads((folder / "report.json").read_text()), folder)
    if args.report_only:
        trials = done
    else:
        lockstep, realtime = ([t for t in group if t not in done] for group in (lockstep, realtime))
        print(f"servo_targets: {len(lockstep)} lockstep trials ({args.workers} at a time), {len(realtime)} realtime ones"
              + (f"; {len(done)} already run" if done else ""))
        with ThreadPoolExecutor(max_workers=args.workers) as pool:
            # domain ids wrap around inside base .. min(base + count, LARGEST_DOMAIN_ID + 1) - 1
            domains = range(args.domain_base, min(args.domain_base + args.domain_count, LARGEST_DOMAIN_ID + 1))
            list(pool.map(lambda item: run(item[1], item[0], args.out, domains, args.renderer, args.supersampling),
                          enumerate(lockstep)))
        for index, trial in enumerate(realtime):
            run(trial, len(lockstep) + index, args.out, domains, args.renderer, args.supersampling)
    result = {"supersampling": args.supersampling or 1, "groups": summary(trials),
              "trials": [{"group": t.group, "label": t.label, "scenario": t.scenario,
                                                     "seed": t.seed, **t.result} for t in trials]}
    write_atomically(args.out / "servo_targets.json", json.dumps(json_ready(result), indent=1))
    print(f"\nservo_targets: {args.out / 'servo_targets.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
