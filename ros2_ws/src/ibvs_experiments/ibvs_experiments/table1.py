"""``ibvs_table1``: the paper's Table 1 through the real node graph (lockstep sim), with figures.

Cases (``--case``): ``mono`` (monocular IBVS, depth of the set-point), ``stereo`` (stereo IBVS),
``stereo_kf``, ``stereo_ekf``, ``stereo_rls`` (stereo IBVS with the target predictor's estimator and the
Eq. 30 feed-forward). Scenarios (``--scenario`` names of ``scara_driver_sim/config/scenarios`` or
``--scenario-file`` paths): by default the static grasp and the part on a line, on a curve, on a
figure-eight and on a conveyor. Each (case, scenario, seed) is one ``ibvs_pick_place --task track`` trial
of ``--duration`` sim seconds; the seed sets the scenario's seed (image noise of ``--noise-std`` grey
levels, random walks). Metrics: :mod:`ibvs_experiments.trial_metrics`; the camera speeds at t = 0 are those
of the first command (left camera, forward kinematics); the time-optimal bound is the least time the
joints need from the start pose to the servo pose at their velocity limits.

Writes ``--out``/``table1.md`` (the report), ``table1.json`` (or ``--json``), one PNG per scenario and
each trial's ``report.json`` under ``runs/``; ``--report-only`` rebuilds all of it from those reports.
``--verge-angle`` runs the trials with a toed-in rig (calibration files from the scenario's ground truth) and
the tracker's row tolerance at 3 px: left and right see a verged marker in different perspective, so
their corner errors (up to 0.9 px at 320x240) no longer cancel in the row difference as in a parallel rig.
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
from ibvs_core.files import write_atomically
from ibvs_experiments.pick_and_place import build_parser, run_trial
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_experiments.trial_metrics import json_ready, tracking_figures
from scara_description.kinematics import ScaraKinematics
from scara_driver_sim.scenario import load_scenario

CASES = {"mono": ("mono", "none"), "stereo": ("stereo", "none"), "stereo_kf": ("stereo", "kf"),
         "stereo_ekf": ("stereo", "ekf"), "stereo_rls": ("stereo", "rls")}
CASE_LABELS = {"mono": "Monocular IBVS", "stereo": "stereo IBVS", "stereo_kf": "stereo IBVS + KF",
               "stereo_ekf": "stereo IBVS + EKF", "stereo_rls": "stereo IBVS + RLS"}
DEFAULT_SCENARIOS = ("static_aruco", "linear", "circular", "figure_eight", "conveyor")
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


def run_one(case: str, scenario: Path, seed: int, args: argparse.Namespace, out: Path) -> dict:
    """One trial (``out/report.json``); returns its summary."""
    out.mkdir(parents=True, exist_ok=True)
    data = yaml.safe_load(scenario.read_text()) or {}
    data["seed"] = seed
    data["camera"] = {**data.get("camera", {}), "noise_std": args.noise_std, "verge_angle": args.verge_angle}
    seeded = out / f"{scenario.stem}.yaml"
    write_atomically(seeded, yaml.safe_dump(data, sort_keys=False))
    mode, estimator = CASES[case]
    argv = ["--task", "track", "--scenario", str(seeded), "--mode", mode, "--estimator", estimator,
            "--duration", str(args.duration), "--out", str(out), "--converge-px", str(args.converge_px)]
    if args.small:
        argv.append("--small")
    if args.verge_angle > 0.0:
        argv += ["--row-tolerance", str(VERGED_ROW_TOLERANCE_PX)]
    report = run_trial(build_parser().parse_args(argv))
    write_atomically(out / "report.json", json.dumps(json_ready(report), indent=1))
    return run_summary(case, scenario.stem, seed, out, args.converge_px)


def run_summary(case: str, scenario: str, seed: int, out: Path, converge_px: float) -> dict:
    """The figures of the trial in ``out`` (its report.json), recomputed from its series."""
    report = json.loads((out / "report.json").read_text())
    series = report.get("series", {})
    figures = tracking_figures(series.get("t", []), series.get("max_point_error_px", []),
                               series.get("mean_point_error_px", []), converge_px).as_dict()
    twist = np.array(series.get("camera_twist") or [[np.nan] * 6], dtype=float)
    finite = np.flatnonzero(np.isfinite(twist).all(axis=1))
    twist = twist[finite[:1]] if finite.size else twist[:1]
    converged = figures["convergence_time_s"] is not None
    return {"case": case, "scenario": scenario, "seed": seed, **figures,
            "success": bool(converged and report.get("joint_limit_violations") == 0 and not report.get("dead_nodes")
                            and not str(report.get("final_state", "")).startswith("FAULT")),
            "initial_camera_linear_speed_m_s": float(np.linalg.norm(twist[0, :3])),
            "initial_camera_angular_speed_rad_s": float(np.linalg.norm(twist[0, 3:])),
            "joint_limit_violations": report.get("joint_limit_violations"),
            "proportional_lag_px": report.get("proportional_lag_px"),
            "time_optimal_bound_s": time_optimal_bound(out / f"{scenario}.yaml", build_parser().parse_args([]).clearance),
            "duration_s": report.get("duration_s"), "wall_time_s": report.get("wall_time_s"), "error": report.get("error"),
            "report": str(out / "report.json")}


def _stat(values: list) -> str:
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return "n/a"
    return f"{np.mean(values):.2f}" if len(values) == 1 else f"{np.mean(values):.2f} ± {np.std(values):.2f}"


def markdown_report(runs: list[dict], args: argparse.Namespace, wall_time: float) -> str:
    """Table 1 shaped report: one row per case, then every (case, scenario) with its seeds."""
    moving = [r for r in runs if not r["scenario"].startswith("static")]
    static = [r for r in runs if r["scenario"].startswith("static")]
    cases = [c for c in CASES if any(r["case"] == c for r in runs)]
    durations = sorted({r["duration_s"] for r in runs if r.get("duration_s")}) or [args.duration]
    lines = [f"# Table 1, measured ({len(runs)} trials, {'/'.join(f'{d:g}' for d in durations)} sim s each, "
             f"{'320x240' if args.small else '640x480'} images, noise {args.noise_std} grey levels, "
             f"trial wall time {wall_time / 60:.1f} min)", "",
             "Convergence: first time after which the max point error stays in the band max(converge_px, "
             f"1.2 x p95 of its final third), converge_px = {args.converge_px}; tracking error: RMS of the mean "
             "point error after convergence (moving scenarios). Speeds: the camera twist of the first command.", "",
             "| IBVS case | convergence, static (s) | convergence, moving (s) | tracking RMS, moving (px) | "
             "tracking max, moving (px) | angular speed t=0 (deg/s) | linear speed t=0 (mm/s) | "
             "joint-limit violations | success | paper: conv. (s) / track (px) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for case in cases:
        mine = [r for r in runs if r["case"] == case]
        paper = PAPER_TABLE1[case]
        lines.append(
            f"| {CASE_LABELS[case]} | {_stat([r['convergence_time_s'] for r in static if r['case'] == case])} | "
            f"{_stat([r['convergence_time_s'] for r in moving if r['case'] == case])} | "
            f"{_stat([r['tracking_rms_px'] for r in moving if r['case'] == case])} | "
            f"{_stat([r['tracking_max_px'] for r in moving if r['case'] == case])} | "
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
    failed = [r for r in runs if r.get("error")]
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
    reports = {r["case"]: json.loads(Path(r["report"]).read_text()) for r in runs
               if r["scenario"] == scenario and r["seed"] == min(x["seed"] for x in runs) and r["report"]}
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


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="ibvs_table1", description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=tuple(CASES), help="repeatable; default: all five")
    parser.add_argument("--scenario", action="append", help="shipped scenario name (repeatable)")
    parser.add_argument("--scenario-file", action="append", type=Path, help="your own scenario YAML (repeatable)")
    parser.add_argument("--seed", action="append", type=int, help="repeatable; default: 0 1")
    parser.add_argument("--duration", type=float, default=15.0, help="sim seconds of servoing per trial")
    parser.add_argument("--noise-std", type=float, default=1.0, help="image noise (grey levels)")
    parser.add_argument("--converge-px", type=float, default=1.5)
    parser.add_argument("--full-size", dest="small", action="store_false", help="640x480 images (slower)")
    parser.add_argument("--verge-angle", type=float, default=0.0, help="toe-in of the rig (rad); 0 = parallel")
    parser.add_argument("--resume", action="store_true", help="keep the trials already in OUT/runs, run the rest")
    parser.add_argument("--report-only", action="store_true",
                        help="rebuild the report from the trials already in OUT/runs (current metrics)")
    parser.add_argument("--out", type=Path, default=Path("results/table1"))
    parser.add_argument("--json", type=Path, default=None, help="machine-readable results (default OUT/table1.json)")
    args = parser.parse_args(argv)
    cases = args.case or list(CASES)
    scenarios = [scenario_path(n) for n in (args.scenario or ())] + list(args.scenario_file or ())
    scenarios = scenarios or [scenario_path(n) for n in DEFAULT_SCENARIOS]
    missing = [str(s) for s in scenarios if not s.is_file()]
    if missing:
        parser.error(f"scenario file(s) not found: {missing}")
    seeds = args.seed or [0, 1]
    trials = [(c, s, seed) for s in scenarios for c in cases for seed in seeds]
    runs, started = [], time.monotonic()
    for index, (case, scenario, seed) in enumerate(trials, 1):
        elapsed = time.monotonic() - started
        eta = "" if index == 1 else f", about {elapsed / (index - 1) * (len(trials) - index + 1) / 60:.0f} min left"
        bar = "#" * (20 * (index - 1) // len(trials))
        print(f"[{bar:<20}] {index}/{len(trials)} {case} on {scenario.stem}, seed {seed}{eta}", flush=True)
        folder = args.out / "runs" / f"{scenario.stem}_{case}_s{seed}"
        done = (folder / "report.json").is_file() and (args.report_only or args.resume)
        try:
            run = run_summary(case, scenario.stem, seed, folder, args.converge_px) if done else \
                run_one(case, scenario, seed, args, folder)
        except Exception as exc:  # one broken trial is reported, the benchmark goes on
            run = {"case": case, "scenario": scenario.stem, "seed": seed, "success": False,
                   "error": f"{type(exc).__name__}: {exc}", "convergence_time_s": None, "tracking_rms_px": None,
                   "tracking_max_px": None, "initial_camera_linear_speed_m_s": float("nan"),
                   "initial_camera_angular_speed_rad_s": float("nan"), "joint_limit_violations": None,
                   "proportional_lag_px": None, "time_optimal_bound_s": None, "wall_time_s": None,
                   "duration_s": None, "report": ""}
        runs.append(run)
        print(f"    convergence {run['convergence_time_s']} s, tracking RMS {run['tracking_rms_px']} px, "
              f"{'ok' if run['success'] else 'FAILED'}", flush=True)
    wall = sum(r["wall_time_s"] or 0.0 for r in runs)
    write_atomically(args.json or args.out / "table1.json", json.dumps(json_ready(
        {"cases": cases, "scenarios": [s.stem for s in scenarios], "seeds": seeds, "duration_s": args.duration,
         "noise_std": args.noise_std, "small_images": args.small, "wall_time_s": wall, "runs": runs}), indent=1))
    report = markdown_report(runs, args, wall)
    for scenario in scenarios:
        figure = args.out / f"table1_{scenario.stem}.png"
        plot_scenario(scenario.stem, runs, figure)
        report += f"\n![{scenario.stem}]({figure.name})\n"
    write_atomically(args.out / "table1.md", report)
    print(report)
    return 0 if all(r["success"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
