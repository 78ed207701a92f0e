"""The loop's image -> command latency of this tree against an older commit's, interleaved in one run.

This machine's speed drifts up to 3x from hour to hour, so a latency target set in milliseconds on the day an
issue was filed is checked here against the tree of that day run in the same hour: the old commit is checked
out into a temporary git worktree and its packages are put first on ``PYTHONPATH`` (they then shadow the
editable installs of this tree). Each round runs, one after the other: the old tree, this tree with separate
processes, this tree composed (``--composed``). Each run is ``ibvs_pick_place --task track --scenario
circular --estimator ekf`` in lockstep at 640x480 for ``--duration`` sim seconds, with each tree's defaults;
the figure is the runner's observer's image -> command latency (``latency_ms`` of the report: its receipt of
the raw image to its receipt of the command), which both trees measure the same way. Prints each run, the
medians, the new-to-old ratios and the old baseline scaled to ``--baseline-ms`` (the figure the issue
quotes); writes JSON.

    python benchmarks/latency_against_commit.py --commit 3be2603 [--rounds 2] [--baseline-ms 21.4]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from ibvs_common.ros_env import ros_environment
from ibvs_core.files import write_atomically

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {"old": [], "separate": [], "composed": ["--composed"]}


def run(variant: str, old_tree: Path, out: Path, args: argparse.Namespace, domain_id: int) -> dict:
    """One tracking trial of ``variant``; its latency figures."""
    env = {**os.environ, **ros_environment(domain_id=domain_id, log_dir=out / "ros_log")}
    if variant == "old":
        env["PYTHONPATH"] = os.pathsep.join(str(p) for p in sorted((old_tree / "ros2_ws" / "src").iterdir())
                                            if p.is_dir())
    done = subprocess.run([sys.executable, "-m", "ibvs_experiments.pick_and_place", "--task", "track", "--scenario",
                           "circular", "--estimator", "ekf", "--duration", str(args.duration), "--out", str(out),
                           *VARIANTS[variant]], env=env, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    report_file = out / "report.json"
    if not report_file.exists():
        raise SystemExit(f"{variant}: no report (exit {done.returncode}): {done.stderr.strip()[-400:]}")
    report = json.loads(report_file.read_text())
    latency = report.get("latency_ms", {})
    return {"variant": variant, "image_to_command_ms": latency, "tracking_rms_px": report.get("tracking_rms_px"),
            "success": report.get("success")}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", required=True, help="the older commit (any git revision)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--duration", type=float, default=10.0, help="sim seconds of tracking a run")
    parser.add_argument("--baseline-ms", type=float, default=None,
                        help="the old tree's figure as first measured (to scale this hour's runs to it)")
    parser.add_argument("--domain-id", type=int, default=71)
    parser.add_argument("--out", type=Path, default=Path("results/latency_against_commit"))
    parser.add_argument("--json", type=Path, default=Path("results/latency_against_commit.json"))
    args = parser.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", args.commit], cwd=ROOT, check=True,
                            capture_output=True, text=True).stdout.strip()
    runs = []
    with tempfile.TemporaryDirectory(prefix="ibvs_old_tree_") as scratch:
        old_tree = Path(scratch) / commit
        subprocess.run(["git", "worktree", "add", "--detach", str(old_tree), commit], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            for round_ in range(1, args.rounds + 1):
                for k, variant in enumerate(VARIANTS):
                    result = run(variant, old_tree, args.out / f"{variant}_{round_}", args, args.domain_id + k)
                    runs.append({"round": round_, **result})
                    latency = result["image_to_command_ms"]
                    print(f"  round {round_} {variant:9s} median {latency.get('median', float('nan')):5.1f} ms, "
                          f"p99 {latency.get('p99', float('nan')):5.1f} ms, {latency.get('samples', 0)} frames, "
                          f"tracking RMS {result['tracking_rms_px']}", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=ROOT, capture_output=True)
    medians = {variant: statistics.median(r["image_to_command_ms"]["median"] for r in runs
                                          if r["variant"] == variant and r["image_to_command_ms"])
               for variant in VARIANTS}
    summary = {"commit": commit, "medians_ms": medians,
               "ratio_to_old": {v: medians[v] / medians["old"] for v in ("separate", "composed")}}
    if args.baseline_ms is not None:
        summary["scaled_to_baseline_ms"] = {v: args.baseline_ms * summary["ratio_to_old"][v]
                                            for v in ("separate", "composed")}
    for variant, value in medians.items():
        line = f"{variant}: median of medians {value:.1f} ms"
        if variant != "old":
            line += f", {summary['ratio_to_old'][variant]:.2f} of {commit}'s"
            if args.baseline_ms is not None:
                line += f" = {summary['scaled_to_baseline_ms'][variant]:.1f} ms of its {args.baseline_ms} ms"
        print(line)
    write_atomically(args.json, json.dumps({"settings": {k: str(v) if isinstance(v, Path) else v
                                                         for k, v in vars(args).items()},
                                            "summary": summary, "runs": runs}, indent=1))
    print(f"latency_against_commit: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
