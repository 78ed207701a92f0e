"""``ibvs_table1``: the paper's Table 1 through the real node graph (lockstep sim), with figures.

Cases (``--case``): ``mono`` (the paper's monocular IBVS: "the image interaction matrix is not updated", so
L is evaluated once, at the desired features with the set-point's depth), ``mono_known_depth`` (an extra
row: L at the current features with the set-point's depth, a bound the paper's mono cannot reach),
``stereo`` (stereo IBVS), ``stereo_kf``, ``stereo_ekf``, ``stereo_rls`` (stereo IBVS with the target
predictor's estimator and the Eq. 30 feed-forward), ``stereo_ca`` (an extra row: the constant-acceleration
Kalman filter). Scenarios (``--scenario`` names of ``scara_driver_sim/config/scenarios`` or
``--scenario-file`` paths): by default the static grasp and the part on a line, on a curve, on a
figure-eight and on a conveyor. Each (case, scenario, seed) is one ``ibvs_pick_place --task track`` trial
of ``--duration`` sim seconds; the seed sets the scenario's seed (image noise, random walks) and, the
trials being run in lockstep with the sim held until the pipeline is up and the servo enabled at a fixed
sim time, one seed gives one result. Five seeds by default; each cell reports the median and the min-max
over its seeds. Shipped scenarios get ``--noise-std`` grey levels of image noise (1 by default); a
``--scenario-file`` keeps its own camera settings unless ``--noise-std`` is given.
With ``--grasp`` each moving (case, scenario, seed) is also picked and placed (``--task pick_place``, the same
seeded scenario): the grasp time (enable -> part held) and the successes join the table. Metrics:
:mod:`ibvs_experiments.trial_metrics`; the camera speeds at t = 0 are those
of the first command (left camera, forward kinematics); the time-optimal bound is the least time the
joints need from the start pose to the servo pose at their velocity limits.

Writes ``--out``/``table1.md`` (the report), ``table1.json`` (or ``--json``), one PNG per scenario and
each trial's ``report.json`` under ``runs/``; ``--report-only`` rebuilds all of it from those reports.
The paper's parallel vs non-parallel comparison is a table of its own: the stereo cases run again on
``--verged-scenario`` (static and circle by default) with a rig toed in by ``--verge-angle`` (0.1 rad by
default; 0 skips it), calibration files from the scenario's ground truth and the tracker's row tolerance
at 3 px: left and right see a verged marker in different perspective, so their corner errors (up to 0.9 px
at 320x240) no longer cancel in the row difference as in a parallel rig.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from ibvs_common.paths import package_share
from ibvs_controller.setpoint import load_setpoint
from ibvs_core.files import write_atomically
from ibvs_experiments.pick_and_place import build_parser, run_trial, stop_on_sigterm
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_experiments.trial_metrics import json_ready, series_errors, tracking_figures
from scara_description.kinematics import ScaraKinematics
from scara_driver_sim.scenario import load_scenario

CASES = {"mono": ("mono", "none", "desired"), "mono_known_depth": ("mono", "none", "current"),
         "stereo": ("stereo", "none", "current"), "stereo_kf": ("stereo", "kf", "current"),
         "stereo_ekf": ("stereo", "ekf", "current"), "stereo_rls": ("stereo", "rls", "current"),
         "stereo_ca": ("stereo", "ca", "current")}
CASE_LABELS = {"mono": "Monocular IBVS", "mono_known_depth": "mono with known depth (extra)",
               "stereo": "stereo IBVS", "stereo_kf": "stereo IBVS + KF", "stereo_ekf": "stereo IBVS + EKF",
               "stereo_rls": "stereo IBVS + RLS", "stereo_ca": "stereo IBVS + CA (extra)"}
DEFAULT_SCENARIOS = ("static_aruco", "linear", "circular", "figure_eight", "conveyor")
DEFAULT_VERGED_SCENARIOS = ("static_aruco", "circular")
DEFAULT_SEEDS = (0, 1, 2, 3, 4)
SHIPPED_NOISE_STD = 1.0
VERGED_ROW_TOLERANCE_PX = 3.0
PAPER_TABLE1 = {"mono": (13.8, 18, 95, 170), "stereo": (4.5, 25, 70, 115), "stereo_kf": (3.6, 8.5, 46, 55),
                "stereo_ekf": (2.8, 5, 38, 35), "stereo_rls": (3.8, 10, 69, 73)}


def scenario_path(name: str) -> Path:
    """A shipped scenario by name."""
    return package_share("scara_driver_sim") / "config" / "scenarios" / f"{name}.yaml"


def time_optimal_bound(scenario: Path, clearance: float) -> float:
    """Least time (s) from the start joints to the servo joints at the joint velocity limits."""
    _, _, _, q_servo = scenario_setpoint(scenario, clearance)
    kinematics = ScaraKinematics()
    start = np.array(load_scenario(scenario).robot_start)
    return float(np.max(np.abs(q_servo - start) / kinematics.velocity_limits))


def trial_scenario(scenario: Path, seed: int, verge_angle: float | None, noise_std: float | None) -> dict:
    """The scenario of one trial: its seed, and the camera settings the run asks for (a user's file keeps its
    own unless they are given; shipped scenarios get the Table 1 noise)."""
    data = yaml.safe_load(scenario.read_text()) or {}
    data["seed"] = seed
    camera = dict(data.get("camera", {}))
    if noise_std is None and scenario.parent == scenario_path("static_aruco").parent:
        noise_std = SHIPPED_NOISE_STD
    if noise_std is not None:
        camera["noise_std"] = noise_std
    if verge_angle is not None:
        camera["verge_angle"] = verge_angle
    data["camera"] = camera
    return data


def run_one(case: str, scenario: Path, seed: int, verge_angle: float | None, args: argparse.Namespace,
            out: Path) -> dict:
    """One trial (``out/report.json``); returns its summary."""
    out.mkdir(parents=True, exist_ok=True)
    data = trial_scenario(scenario, seed, verge_angle, args.noise_std)
    seeded = out / f"{scenario.stem}.yaml"
    write_atomically(seeded, yaml.safe_dump(data, sort_keys=False))
    mode, estimator, interaction_at = CASES[case]
    argv = ["--task", "track", "--scenario", str(seeded), "--mode", mode, "--estimator", estimator,
            "--interaction-at", interaction_at, "--duration", str(args.duration), "--out", str(out),
            "--converge-px", str(args.converge_px)]
    if args.small:
        argv.append("--small")
    if args.gain is not None:
        argv += ["--gain", str(args.gain)]
    if data["camera"].get("verge_angle", 0.0) > 0.0:
        argv += ["--row-tolerance", str(VERGED_ROW_TOLERANCE_PX)]
    report = run_trial(build_parser().parse_args(argv))
    write_atomically(out / "report.json", json.dumps(json_ready(report), indent=1))
    if args.grasp and data.get("path", {}).get("type", "static") != "static":
        grasp_argv = [a if a != "track" else "pick_place" for a in argv]
        grasp_argv[grasp_argv.index("--out") + 1] = str(out / "grasp")
        grasp = run_trial(build_parser().parse_args(grasp_argv))
        write_atomically(out / "grasp" / "report.json", json.dumps(json_ready(grasp), indent=1))
    return run_summary(case, scenario.stem, seed, out, args.converge_px, args.tracking_bound_px)


def run_summary(case: str, scenario: str, seed: int, out: Path, converge_px: float, tracking_bound_px: float) -> dict:
    """The figures of the trial in ``out`` (its report.json), recomputed from its series."""
    report = json.loads((out / "report.json").read_text())
    seeded = yaml.safe_load((out / f"{scenario}.yaml").read_text()) or {}
    verge_angle = float(seeded.get("camera", {}).get("verge_angle", 0.0))
    series = report.get("series", {})
    setpoint = load_setpoint(out / "setpoint.yaml") if (out / "setpoint.yaml").is_file() else None
    goal = (None, None) if setpoint is None else (setpoint.left, setpoint.right)
    figures = tracking_figures(*series_errors(series, *goal, report.get("mode", "stereo")), converge_px).as_dict()
    twist = np.array(series.get("camera_twist") or [[np.nan] * 6], dtype=float)
    finite = np.flatnonzero(np.isfinite(twist).all(axis=1))
    twist = twist[finite[:1]] if finite.size else twist[:1]
    grasp_file = out / "grasp" / "report.json"
    grasp = json.loads(grasp_file.read_text()) if grasp_file.is_file() else None
    converged = figures["convergence_time_s"] is not None
    rms = figures.get("tracking_rms_px")
    tracked = rms is None or rms <= tracking_bound_px
    return {"case": case, "scenario": scenario, "seed": seed, "verge_angle": verge_angle, **figures,
            "success": bool(converged and tracked and report.get("joint_limit_violations") == 0
                            and not report.get("dead_nodes") and not str(report.get("final_state", "")).startswith("FAULT")),
            "tracking_bound_px": tracking_bound_px,
            "grasp_time_s": None if grasp is None else grasp.get("grasp_time_s"),
            "grasp_success": None if grasp is None else bool(grasp.get("success")),
            "grasp_misalignment_mm": None if grasp is None else grasp.get("grasp_misalignment_mm"),
            "initial_camera_linear_speed_m_s": float(np.linalg.norm(twist[0, :3])),
            "initial_camera_angular_speed_rad_s": float(np.linalg.norm(twist[0, 3:])),
            "joint_limit_violations": report.get("joint_limit_violations"),
            "proportional_lag_px": report.get("proportional_lag_px"),
            "time_optimal_bound_s": time_optimal_bound(out / f"{scenario}.yaml", build_parser().parse_args([]).clearance),
            "duration_s": report.get("duration_s"), "wall_time_s": report.get("wall_time_s"), "error": report.get("error"),
            "report": str(out / "report.json")}


def _stat(values: list) -> str:
    """Median and min-max of the finite values (n/a when none), and ``k of n`` when only k of the n trials
    have one (e.g. the seeds that converged): a median over the successes alone must not read as all."""
    finite = [v for v in values if v is not None and np.isfinite(v)]
    if not finite:
        return "n/a"
    share = "" if len(finite) == len(values) else f", {len(finite)} of {len(values)}"
    if len(finite) == 1:
        return f"{finite[0]:.2f}{share}"
    return f"{np.median(finite):.2f} ({np.min(finite):.2f}-{np.max(finite):.2f}){share}"


def _grasps(runs: list[dict], case: str) -> str:
    """``successes/trials`` of the pick and places of a case (``n/a`` without ``--grasp``)."""
    picks = [r["grasp_success"] for r in runs if r["case"] == case and r.get("grasp_success") is not None]
    return f"{sum(picks)}/{len(picks)}" if picks else "n/a"


def markdown_report(all_runs: list[dict], args: argparse.Namespace, wall_time: float) -> str:
    """Table 1 shaped report: one row per case, then every (case, scenario) with its seeds, then the parallel
    vs verged rig."""
    runs = [r for r in all_runs if not r.get("verged")]
    verged = [r for r in all_runs if r.get("verged")]
    moving = [r for r in runs if not r["scenario"].startswith("static")]
    static = [r for r in runs if r["scenario"].startswith("static")]
    cases = [c for c in CASES if any(r["case"] == c for r in runs)]
    durations = sorted({r["duration_s"] for r in runs if r.get("duration_s")}) or [args.duration]
    lines = [f"# Table 1, measured ({len(all_runs)} trials, {'/'.join(f'{d:g}' for d in durations)} sim s each, "
             f"{'320x240' if args.small else '640x480'} images, noise "
             f"{SHIPPED_NOISE_STD if args.noise_std is None else args.noise_std} grey levels, "
             f"trial wall time {wall_time / 60:.1f} min)", "",
             "Each cell: the median over the seeds, then (min-max).", "",
             "Convergence: first time after which the max point error stays in the band max(converge_px, "
             f"1.2 x p95 of its final third), converge_px = {args.converge_px}; tracking error: RMS of the mean "
             "point error after convergence (moving scenarios); a trial succeeds if it converged, tracked within "
             f"{args.tracking_bound_px} px RMS and left no joint limit. Speeds: the camera twist of the first command.", "",
             "| IBVS case | convergence, static (s) | convergence, moving (s) | tracking RMS, moving (px) | "
             "tracking max, moving (px) | grasp time, moving (s) | picked and placed, moving | "
             "angular speed t=0 (deg/s) | linear speed t=0 (mm/s) | "
             "joint-limit violations | success | paper: conv. (s) / track (px) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in cases:
        mine = [r for r in runs if r["case"] == case]
        paper = PAPER_TABLE1.get(case, ("n/a", "", "", "n/a"))
        lines.append(
            f"| {CASE_LABELS[case]} | {_stat([r['convergence_time_s'] for r in static if r['case'] == case])} | "
            f"{_stat([r['convergence_time_s'] for r in moving if r['case'] == case])} | "
            f"{_stat([r['tracking_rms_px'] for r in moving if r['case'] == case])} | "
            f"{_stat([r['tracking_max_px'] for r in moving if r['case'] == case])} | "
            f"{_stat([r.get('grasp_time_s') for r in moving if r['case'] == case])} | {_grasps(moving, case)} | "
            f"{_stat([np.degrees(r['initial_camera_angular_speed_rad_s']) for r in mine])} | "
            f"{_stat([1e3 * r['initial_camera_linear_speed_m_s'] for r in mine])} | "
            f"{sum(r['joint_limit_violations'] or 0 for r in mine)} | {sum(r['success'] for r in mine)}/{len(mine)} | "
            f"{paper[0]} / {paper[3]} |")
    lines += ["", "## Every case and scenario", "",
              "| case | scenario | seeds | convergence (s) | tracking RMS (px) | tracking max (px) | "
              "proportional lag f v/(Z λ) (px) | time-optimal bound (s) | success |", "|---|---|---|---|---|---|---|---|---|"]
    for case in cases:
        for scenario in dict.fromkeys(r["scenario"] for r in runs):
            group = [r for r in runs if r["case"] == case and r["scenario"] == scenario]
            if group:
                lines.append(f"| {case} | {scenario} | {len(group)} | {_stat([r['convergence_time_s'] for r in group])} | "
                             f"{_stat([r['tracking_rms_px'] for r in group])} | "
                             f"{_stat([r['tracking_max_px'] for r in group])} | "
                             f"{_stat([r['proportional_lag_px'] for r in group])} | "
                             f"{_stat([r['time_optimal_bound_s'] for r in group])} | "
                             f"{sum(r['success'] for r in group)}/{len(group)} |")
    if verged:
        angles = sorted({r["verge_angle"] for r in verged})
        lines += ["", f"## Parallel vs verged rig (toe-in {', '.join(f'{a:g}' for a in angles)} rad)", "",
                  "| case | scenario | seeds | convergence, parallel (s) | convergence, verged (s) | "
                  "tracking RMS, parallel (px) | tracking RMS, verged (px) | linear speed t=0, parallel / verged (mm/s) |",
                  "|---|---|---|---|---|---|---|---|"]
        for case in dict.fromkeys(r["case"] for r in verged):
            for scenario in dict.fromkeys(r["scenario"] for r in verged):
                toed = [r for r in verged if r["case"] == case and r["scenario"] == scenario]
                flat = [r for r in runs if r["case"] == case and r["scenario"] == scenario]
                if toed:
                    lines.append(
                        f"| {case} | {scenario} | {len(toed)} | {_stat([r['convergence_time_s'] for r in flat])} | "
                        f"{_stat([r['convergence_time_s'] for r in toed])} | "
                        f"{_stat([r['tracking_rms_px'] for r in flat])} | {_stat([r['tracking_rms_px'] for r in toed])} | "
                        f"{_stat([1e3 * r['initial_camera_linear_speed_m_s'] for r in flat])} / "
                        f"{_stat([1e3 * r['initial_camera_linear_speed_m_s'] for r in toed])} |")
    failed = [r for r in all_runs if r.get("error")]
    if failed:
        lines += ["", "## Trials that did not run to the end", ""]
        lines += [f"- {r['case']} / {r['scenario']} / seed {r['seed']}: {r['error']}" for r in failed]
    return "\n".join(lines) + "\n"


def plot_scenario(scenario: str, runs: list[dict], path: Path) -> None:
    """The paper's Figs 2-8 for one scenario: errors, velocities, feature trajectories, gripper path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scara_description.urdf import TOOL_LENGTH

    kinematics = ScaraKinematics()
    first_seed = min(r["seed"] for r in runs if r["scenario"] == scenario)
    reports = {r["case"]: json.loads(Path(r["report"]).read_text()) for r in runs
               if r["scenario"] == scenario and r["seed"] == first_seed and r["report"]}
    figure = plt.figure(figsize=(16, 10))
    axes = [figure.add_subplot(2, 3, i + 1) for i in range(5)] + [figure.add_subplot(2, 3, 6, projection="3d")]
    focus = "stereo_ekf" if "stereo_ekf" in reports else next(iter(reports))
    for case, report in reports.items():
        series = report.get("series", {})
        if not series.get("t"):
            continue
        t = np.array(series["t"])
        axes[0].plot(t, series["max_point_error_px"], label=CASE_LABELS[case])
        twist = np.array(series["camera_twist"], dtype=float)
        axes[1].plot(t, 1e3 * np.linalg.norm(twist[:, :3], axis=1), label=CASE_LABELS[case])
        positions = np.array(series["joint_positions"], dtype=float)
        positions = positions[np.isfinite(positions).all(axis=1)]
        tips = np.array([kinematics.forward(q)[:3, 3] for q in positions]) - [0.0, 0.0, TOOL_LENGTH]
        axes[5].plot(tips[:, 0], tips[:, 1], tips[:, 2], label=CASE_LABELS[case])
    series = reports[focus].get("series", {})
    if series.get("t"):
        t = np.array(series["t"])
        velocities = np.array(series["joint_velocities"], dtype=float)
        for j, name in enumerate(kinematics.joint_names):
            axes[2].plot(t, velocities[:, j], label=f"{name} ({'m/s' if j == 2 else 'rad/s'})")
        pixels = np.array(series["feature_pixels"], dtype=float)
        for side, axis, offset in (("left", axes[3], 0), ("right", axes[4], 2)):
            for k in range(pixels.shape[1]):
                axis.plot(pixels[:, k, offset], pixels[:, k, offset + 1], lw=1)
                axis.plot(pixels[0, k, offset], pixels[0, k, offset + 1], "o", color="grey")
                axis.plot(pixels[-1, k, offset], pixels[-1, k, offset + 1], "x", color="black")
            axis.set(title=f"{CASE_LABELS[focus]}: features, {side} image (o start, x end)", xlabel="u (px)",
                     ylabel="v (px)")
            axis.invert_yaxis()
    axes[0].set(title="max point error", xlabel="t (s)", ylabel="px", yscale="log")
    axes[1].set(title="camera linear speed", xlabel="t (s)", ylabel="mm/s")
    axes[2].set(title=f"{CASE_LABELS[focus]}: joint velocity commands", xlabel="t (s)", ylabel="rad/s, m/s")
    axes[5].set(title="suction tip path (base frame)", xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    for axis in (axes[0], axes[1], axes[2]):
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    axes[5].legend(fontsize=7)
    figure.suptitle(f"scenario {scenario}")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def table_parser() -> argparse.ArgumentParser:
    """The benchmark's options."""
    parser = argparse.ArgumentParser(prog="ibvs_table1", description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=tuple(CASES), help="repeatable; default: all of them")
    parser.add_argument("--scenario", action="append", help="shipped scenario name (repeatable)")
    parser.add_argument("--scenario-file", action="append", type=Path, help="your own scenario YAML (repeatable)")
    parser.add_argument("--seed", action="append", type=int, help="repeatable; default: 0 1 2 3 4")
    parser.add_argument("--duration", type=float, default=10.0, help="sim seconds of servoing per trial")
    parser.add_argument("--noise-std", type=float, default=None,
                        help=f"image noise (grey levels); default {SHIPPED_NOISE_STD} on shipped scenarios, a "
                             "scenario file's own")
    parser.add_argument("--converge-px", type=float, default=1.5)
    parser.add_argument("--gain", type=float, default=None,
                        help="a constant lambda (1/s) for every trial instead of the adaptive gain (0.8: the "
                             "figures of docs/table1.md)")
    parser.add_argument("--grasp", action="store_true",
                        help="also pick and place the part on each moving scenario (grasp time column)")
    parser.add_argument("--tracking-bound-px", type=float, default=3.0,
                        help="a moving-scenario trial succeeds only if its tracking RMS is at most this (px)")
    parser.add_argument("--full-size", dest="small", action="store_false", help="640x480 images (slower)")
    parser.add_argument("--verge-angle", type=float, default=0.1,
                        help="toe-in of the verged table's rig (rad); 0: no verged table")
    parser.add_argument("--verged-scenario", action="append",
                        help=f"scenario of the verged table (repeatable; default {' '.join(DEFAULT_VERGED_SCENARIOS)})")
    parser.add_argument("--resume", action="store_true", help="keep the trials already in OUT/runs, run the rest")
    parser.add_argument("--report-only", action="store_true",
                        help="rebuild the report from the trials already in OUT/runs (current metrics); "
                             "one not there is left out (exit code 1), never run")
    parser.add_argument("--out", type=Path, default=Path("results/table1"))
    parser.add_argument("--json", type=Path, default=None, help="machine-readable results (default OUT/table1.json)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = table_parser()
    args = parser.parse_args(argv)
    stop_on_sigterm()
    cases = args.case or list(CASES)
    scenarios = [scenario_path(n) for n in (args.scenario or ())] + list(args.scenario_file or ())
    scenarios = scenarios or [scenario_path(n) for n in DEFAULT_SCENARIOS]
    missing = [str(s) for s in scenarios if not s.is_file()]
    if missing:
        parser.error(f"scenario file(s) not found: {missing}")
    seeds = args.seed or list(DEFAULT_SEEDS)
    trials = [(c, s, seed, None) for s in scenarios for c in cases for seed in seeds]
    if args.verge_angle > 0.0:
        verged_scenarios = [scenario_path(n) for n in (args.verged_scenario or DEFAULT_VERGED_SCENARIOS)]
        trials += [(c, s, seed, args.verge_angle) for s in verged_scenarios for c in cases if c.startswith("stereo")
                   for seed in seeds]
    runs, missing, started = [], [], time.monotonic()
    for index, (case, scenario, seed, verge) in enumerate(trials, 1):
        elapsed = time.monotonic() - started
        eta = "" if index == 1 else f", about {elapsed / (index - 1) * (len(trials) - index + 1) / 60:.0f} min left"
        bar = "#" * (20 * (index - 1) // len(trials))
        rig = "" if verge is None else f", verged {verge:g} rad"
        print(f"[{bar:<20}] {index}/{len(trials)} {case} on {scenario.stem}, seed {seed}{rig}{eta}", flush=True)
        folder = args.out / "runs" / (f"{scenario.stem}_{case}_s{seed}" + ("" if verge is None else f"_verged{verge:g}"))
        done = (folder / "report.json").is_file() and (args.report_only or args.resume)
        if args.report_only and not done:
            missing.append(folder.name)
            print(f"    not in {folder.parent}: left out of the report", flush=True)
            continue
        try:
            run = run_summary(case, scenario.stem, seed, folder, args.converge_px, args.tracking_bound_px) if done else \
                run_one(case, scenario, seed, verge, args, folder)
        except Exception as exc:  # one broken trial is reported, the benchmark goes on
            run = {"case": case, "scenario": scenario.stem, "seed": seed, "verge_angle": verge or 0.0, "success": False,
                   "error": f"{type(exc).__name__}: {exc}", "convergence_time_s": None, "tracking_rms_px": None,
                   "tracking_max_px": None, "initial_camera_linear_speed_m_s": float("nan"),
                   "initial_camera_angular_speed_rad_s": float("nan"), "joint_limit_violations": None,
                   "proportional_lag_px": None, "time_optimal_bound_s": None, "wall_time_s": None,
                   "duration_s": None, "report": ""}
        run["verged"] = verge is not None
        runs.append(run)
        print(f"    convergence {run['convergence_time_s']} s, tracking RMS {run['tracking_rms_px']} px, "
              f"{'ok' if run['success'] else 'FAILED'}", flush=True)
    wall = sum(r["wall_time_s"] or 0.0 for r in runs)
    write_atomically(args.json or args.out / "table1.json", json.dumps(json_ready(
        {"cases": cases, "scenarios": [s.stem for s in scenarios], "seeds": seeds, "duration_s": args.duration,
         "verge_angle": args.verge_angle,
         "noise_std": args.noise_std, "small_images": args.small, "wall_time_s": wall, "runs": runs}), indent=1))
    report = markdown_report(runs, args, wall)
    for scenario in scenarios:
        figure = args.out / f"table1_{scenario.stem}.png"
        measured = [r for r in runs if not r["verged"] and r["report"]]
        if not any(r["scenario"] == scenario.stem for r in measured):
            continue
        plot_scenario(scenario.stem, measured, figure)
        report += f"\n![{scenario.stem}]({figure.name})\n"
    write_atomically(args.out / "table1.md", report)
    print(report)
    if missing:
        print(f"ibvs_table1: {len(missing)} of {len(trials)} trials are not in {args.out / 'runs'} (run them without "
              "--report-only, or with --resume)", file=sys.stderr)
    return 0 if all(r["success"] for r in runs) and not missing else 1


if __name__ == "__main__":
    sys.exit(main())
