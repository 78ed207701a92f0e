"""Benchmark: does MCAP recording slow the control loop?

Runs the same realtime stereo tracking trial three times through the real node graph:
- without a recorder;
- recording the default topics;
- recording the default topics plus both rectified 640x480 image streams.

Reported for each run:
- the image → command latency (median and p99) measured by the runner;
- the servo steps per second of wall time;
- the size of the recording.

Realtime is used, not lockstep: in lockstep a slower loop would only stretch the wall time. Prints a table
and writes JSON (default results/recording.json).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ibvs_core.files import write_atomically
from ibvs_experiments.pick_and_place import build_parser, run_trial
from ibvs_experiments.trial_metrics import json_ready

CASES = {"no recording": None, "default topics": "default",
         "default + both image_rect": "default,/stereo/left/image_rect,/stereo/right/image_rect"}


def main() -> int:
    """Run the three cases, print and save the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=Path("results/recording_benchmark"))
    parser.add_argument("--json", type=Path, default=Path("results/recording.json"))
    args = parser.parse_args()
    rows = []
    for index, (name, topics) in enumerate(CASES.items()):
        out = args.out / f"case_{index}"
        argv = ["--task", "track", "--time-mode", "realtime", "--duration", str(args.duration), "--out", str(out)]
        if topics:
            argv += ["--record", topics]
        report = run_trial(build_parser().parse_args(argv))
        write_atomically(out / "report.json", json.dumps(json_ready(report), indent=1))
        latency = report.get("latency_ms", {"median": float("nan"), "p99": float("nan")})
        recording = out / "recording.mcap"
        rows.append({"case": name, "latency_median_ms": latency.get("median"), "latency_p99_ms": latency.get("p99"),
                     "steps_per_wall_s": report.get("steps", 0) / max(report.get("wall_time_s", 1.0), 1e-9),
                     "servo_steps": report.get("steps"), "recording_mb": recording.stat().st_size / 1e6
                     if recording.is_file() else 0.0})
    print("| case | latency median / p99 (ms) | servo steps | recording (MB) |")
    print("|---|---|---|---|")
    for row in rows:
        print(f"| {row['case']} | {row['latency_median_ms']:.1f} / {row['latency_p99_ms']:.1f} | {row['servo_steps']} | "
              f"{row['recording_mb']:.1f} |")
    write_atomically(args.json, json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
