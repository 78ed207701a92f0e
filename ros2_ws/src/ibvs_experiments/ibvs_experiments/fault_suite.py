"""``ibvs_fault_suite``: each image-stream fault through the real node graph, with what it did to the servo.

Every case is an ``ibvs_pick_place --task track`` trial. The fault injector is active from ``--fault-start``
for ``--fault-duration`` s of image time, then the fault clears. The delay and jitter cases run in
realtime, and so do the frame drops: in lockstep the driver re-sends a frame nobody answered, so a drop
would cost wall time only. The others run in lockstep. By default the fault is active while the servo
converges: from the lockstep enable (1 s) for 2 s in lockstep, and from 1 s for 5 s in realtime, where the
servo is enabled once the pipeline is up (1.8-3.7 s into the trial on this machine) and converges within
about a second (a window from 3 s, the default before the fast servo, found the lockstep servo already
converged, so it showed only that a converged servo stays converged).

Reported per case:
- the states the controller went through (LOST while the target was unusable);
- whether it converged again after the fault (the last time it entered its band, and the final error);
- joint-limit violations;
- with ``--estimator``, the prediction's effect under drops and delay.

Writes ``OUT/fault_suite.md`` and ``OUT/fault_suite.json``. ``--short`` runs three cases (the CI form).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from ibvs_core.files import write_atomically
from ibvs_experiments.pick_and_place import ENABLE_AT_S, build_parser, run_trial, stop_on_sigterm
from ibvs_experiments.trial_metrics import json_ready
from target_predictor.estimators import ESTIMATORS

CASES = {
    "frame_drops_20pct": (("drop_rate=0.2",), "realtime", "servo goes on between frames; converges"),
    "frame_drops_60pct": (("drop_rate=0.6",), "realtime", "slower, converges"),
    "delay_100ms_jitter_30ms": (("delay_s=0.1", "jitter_s=0.03"), "realtime", "converges (lag in the loop)"),
    "left_right_desync_2_frames": (("desync_frames=2",), "lockstep",
                                   "rows disagree while moving (LOST at times); converges"),
    "image_noise_8": (("noise_std=8.0",), "lockstep", "converges, noisier features"),
    "blur_2px": (("blur_sigma=2.0",), "lockstep", "converges, or LOST while the marker is unreadable"),
    "lighting_drop_to_30pct": (("brightness=0.3",), "lockstep", "LOST or slower while dark; recovers"),
    "partial_occlusion_30pct": (("occlusion=0.3",), "lockstep", "LOST while occluded (zero motion); recovers"),
    "target_leaves_view": (("blank=true",), "lockstep", "LOST (zero motion); recovers when it is back"),
}
FINAL_WINDOW_S = 0.5
FAULT_DURATION_S = {"lockstep": 2.0, "realtime": 5.0}
SHORT = ("frame_drops_20pct", "delay_100ms_jitter_30ms", "target_leaves_view")


def final_error(series: dict, window_s: float = FINAL_WINDOW_S) -> float | None:
    """The last measured max point error (px) of a trial's series, if one falls in its last ``window_s``
    seconds (the last frames of a trial may carry no features as the pipeline stops); ``None`` otherwise."""
    times, errors = series.get("t", []), series.get("max_point_error_px", [])
    if not times:
        return None
    for t, error in zip(reversed(times), reversed(errors)):
        if t < times[-1] - window_s:
            return None
        if error is not None and math.isfinite(error):
            return float(error)
    return None


def run_case(name: str, args: argparse.Namespace) -> dict:
    """One fault case; returns its summary."""
    faults, time_mode, expected = CASES[name]
    out = args.out / name
    duration = FAULT_DURATION_S[time_mode] if args.fault_duration is None else args.fault_duration
    argv = ["--task", "track", "--small", "--duration", str(args.duration), "--time-mode", time_mode,
            "--scenario", args.scenario, "--estimator", args.estimator, "--out", str(out),
            "--fault-start", str(args.fault_start), "--fault-duration", str(duration)]
    for fault in faults:
        argv += ["--fault", fault]
    report = run_trial(build_parser().parse_args(argv))
    write_atomically(out / "report.json", json.dumps(json_ready(report), indent=1))
    final = final_error(report.get("series", {}))
    return {"case": name, "faults": list(faults), "time_mode": time_mode, "expected": expected,
            "fault_window_s": [args.fault_start, args.fault_start + duration],
            "enabled_at_s": report.get("enabled_at_sim_s"),
            "states": report.get("states", []), "went_lost": "LOST" in report.get("states", []),
            "converged_after_s": report.get("convergence_time_s"), "final_max_error_px": final,
            "tracking_rms_px": report.get("tracking_rms_px"),
            "joint_limit_violations": report.get("joint_limit_violations"), "dead_nodes": report.get("dead_nodes"),
            "ok": bool(report.get("success")) and final is not None and final < args.recovered_px,
            "error": report.get("error")}


def markdown(rows: list[dict], args: argparse.Namespace) -> str:
    """The suite's table."""
    lines = [f"# Fault suite ({args.scenario}, estimator {args.estimator}, {args.duration} s trials)", "",
             "| fault | mode | expected | fault (s) / enabled at (s) | states | converged after (s) | "
             "final max error (px) | joint-limit violations | ok |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        final = row["final_max_error_px"]
        converged = row["converged_after_s"]
        start, end = row["fault_window_s"]
        enabled = "n/a" if row["enabled_at_s"] is None else f"{row['enabled_at_s']:.2f}"
        lines.append(f"| {row['case']} | {row['time_mode']} | {row['expected']} | {start:g}–{end:g} / {enabled} | "
                     f"{' → '.join(row['states'])} | "
                     f"{'n/a' if converged is None else f'{converged:.2f}'} | {'n/a' if final is None else f'{final:.2f}'} | "
                     f"{row['joint_limit_violations']} | {'yes' if row['ok'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; exit code 1 when a case did not end converged."""
    parser = argparse.ArgumentParser(prog="ibvs_fault_suite", description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=tuple(CASES), help="repeatable; default: all")
    parser.add_argument("--short", action="store_true", help=f"the CI form: {', '.join(SHORT)}")
    parser.add_argument("--scenario", default="static_aruco")
    parser.add_argument("--estimator", default="none", choices=ESTIMATORS)
    parser.add_argument("--duration", type=float, default=12.0)
    parser.add_argument("--fault-start", type=float, default=ENABLE_AT_S, help="image time (s) of the fault's start")
    parser.add_argument("--fault-duration", type=float, default=None,
                        help="s; default: 2 in lockstep, 5 in realtime (covering the enable and the convergence)")
    parser.add_argument("--recovered-px", type=float, default=3.0, help="final max point error of a recovery")
    parser.add_argument("--out", type=Path, default=Path("results/fault_suite"))
    args = parser.parse_args(argv)
    stop_on_sigterm()
    names = list(SHORT) if args.short else args.case or list(CASES)
    rows = []
    for index, name in enumerate(names, 1):
        print(f"[{index}/{len(names)}] {name}", flush=True)
        rows.append(run_case(name, args))
        print(f"    states {' -> '.join(rows[-1]['states'])}; final error {rows[-1]['final_max_error_px']} px; "
              f"{'ok' if rows[-1]['ok'] else 'NOT RECOVERED'}", flush=True)
    write_atomically(args.out / "fault_suite.json", json.dumps(json_ready(rows), indent=1))
    report = markdown(rows, args)
    write_atomically(args.out / "fault_suite.md", report)
    print(report)
    return 0 if all(row["ok"] for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
