"""The loop's latency stage by stage over >= 1,000 frames, on an idle machine and with one core kept busy: the
pipeline in separate processes against composed in one, each without and with the kernel's CPU latency request
held at 0 us (``--cpu-latency-us 0``: idle cores poll instead of halting), interleaved in one run.

The realtime runs are ``ibvs_pick_place --task track`` at 320x240 (the circle, predicted by ``--estimator``: the
paper's EKF by default) of ``--duration`` sim seconds (36 s: ~1,080 frames at 30 fps); the lockstep runs are the
same trial at 640x480 for ``--lockstep-duration`` sim seconds, for the image -> command latency without the
realtime pacing. Figures:

- image -> command at the driver (wall time from the publication of a frame's images to the receipt of the
  command stamped with it, both in the driver: ``image_to_command_age_ms_*`` of its /diagnostics), the loop's
  own figure; and as the runner's observer sees it (its receipt of the raw image to its receipt of the
  command: that observer is one more process on the two cores);
- the stages from the observer's arrival stamps (each including its input's DDS hop), and each node's own
  wall time from callback to output (``<stage>_processing_ms_*``);
- the frames that got no command (dropped: the driver's ``frames_unanswered``, frames published more than
  1 sim s ago whose command never came) and the tracking RMS.

``busy`` runs with another process spinning on one of the two cores; the ``sched_fifo`` runs give the
pipeline's nodes ``SCHED_FIFO`` (``--priority``, needs CAP_SYS_NICE); ``cpu_latency_0`` runs hold the CPU latency
request (needs write access to /dev/cpu_dma_latency). ``--rounds`` repeats the plan, interleaved. The nodes'
executor is ``--executor`` (rclpy's C++ ``EventsExecutor`` by default; ``single``: its
``SingleThreadedExecutor``, the default before, 4-8 ms slower here).

    python benchmarks/latency_breakdown.py --json results/latency_breakdown.json [--duration 36] [--rounds 2]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from ibvs_common.node_runner import EXECUTOR_VARIABLE
from ibvs_common.ros_env import ros_environment
from ibvs_core.files import write_atomically
from ibvs_experiments.trial_metrics import json_ready
from target_predictor.estimators import ESTIMATORS

SPIN = "while True: pass"
PLAN = [("lockstep_640", "idle", "separate", False), ("lockstep_640", "idle", "separate_raw", False),
        ("lockstep_640", "idle", "composed", False), ("lockstep_640", "idle", "composed_raw", False),
        ("lockstep_640", "idle", "composed_pipeline", False),
        ("realtime_320", "idle", "separate", False), ("realtime_320", "idle", "separate_raw", False),
        ("realtime_320", "idle", "composed_pipeline", False),
        ("realtime_320", "busy", "separate", False), ("realtime_320", "busy", "separate", True)]
"""(mode, load, layout, SCHED_FIFO) of each pair of runs: without and with the CPU latency request, one after
the other. Layouts: ``separate`` processes, ``composed`` (every node in one process, the simulator too; no
loop in realtime, where its physics holds the interpreter lock) and ``composed_pipeline`` (the driver in its
own process), the tracker on stereo_camera's rectified pair; ``_raw``: the tracker detects on the raw pair and
rectifies only its feature points (the default since 2026-12-16)."""
LAYOUT_ARGUMENTS = {"separate": ["--tracker-input", "rectified"], "separate_raw": ["--tracker-input", "raw"],
                    "composed": ["--composed", "--tracker-input", "rectified"],
                    "composed_raw": ["--composed", "--tracker-input", "raw"],
                    "composed_pipeline": ["--composed", "pipeline", "--tracker-input", "rectified"]}


def run(label: str, busy: bool, layout: str, realtime: bool, priority: int, cpu_latency: int | None,
        args: argparse.Namespace, domain_id: int) -> dict:
    """One tracking trial; its latency figures."""
    out = args.out / label
    env = {**os.environ, **ros_environment(domain_id=domain_id, log_dir=out / "ros_log"),
           EXECUTOR_VARIABLE: args.executor}
    spinner = subprocess.Popen([sys.executable, "-c", SPIN]) if busy else None
    mode = ["--small", "--time-mode", "realtime", "--duration", str(args.duration)] if realtime else \
        ["--time-mode", "lockstep", "--duration", str(args.lockstep_duration)]
    try:
        subprocess.run([sys.executable, "-m", "ibvs_experiments.pick_and_place", "--task", "track", "--scenario",
                        "circular", "--estimator", args.estimator, "--renderer", "tiny", *mode, "--out", str(out)] +
                       LAYOUT_ARGUMENTS[layout] + ["--realtime-priority", str(priority)] +
                       ([] if cpu_latency is None else ["--cpu-latency-us", str(cpu_latency)]), env=env,
                       capture_output=True, text=True, timeout=900)
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()
    report = json.loads((out / "report.json").read_text())
    stages = report.get("stage_latency_ms", {})
    frames = stages.get("frames", {})
    return {"label": label, "busy_core": busy, "layout": layout, "realtime": realtime, "sched_fifo": priority,
            "executor": args.executor, "estimator": args.estimator, "cpu_latency_us": cpu_latency,
            "cpu_latency_in_force_us": report.get("cpu_latency_in_force_us"),
            "image_to_command_ms": report.get("latency_ms", {}),
            "driver_image_to_command_ms": report.get("driver_image_to_command_ms", {}),
            "stages": {k: v for k, v in stages.items() if k != "frames"},
            "frames": frames, "dropped_frames": report.get("driver_frames_unanswered", -1),
            "tracking_rms_px": report.get("tracking_rms_px"), "convergence_time_s": report.get("convergence_time_s"),
            "real_time_factor": report.get("real_time_factor"),
            "node_reports": report.get("stage_reports", {}), "success": report.get("success")}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=36.0, help="sim seconds of each realtime run")
    parser.add_argument("--lockstep-duration", type=float, default=10.0, help="sim seconds of each lockstep run")
    parser.add_argument("--out", type=Path, default=Path("results/latency_breakdown"))
    parser.add_argument("--json", type=Path, default=Path("results/latency_breakdown.json"))
    parser.add_argument("--domain-id", type=int, default=77)
    parser.add_argument("--priority", type=int, default=10, help="SCHED_FIFO priority of the sched_fifo runs' nodes")
    parser.add_argument("--executor", choices=("events", "single"), default="events", help="the nodes' executor")
    parser.add_argument("--estimator", choices=ESTIMATORS, default="ekf", help="the target predictor's estimator")
    parser.add_argument("--rounds", type=int, default=1, help="repeat the plan this many times, interleaved")
    parser.add_argument("--layout", action="append", choices=tuple(LAYOUT_ARGUMENTS),
                        help="run only the plan's entries of this layout (repeatable; default: all)")
    parser.add_argument("--mode", action="append", choices=("lockstep_640", "realtime_320"),
                        help="run only the plan's entries of this mode (repeatable; default: both)")
    args = parser.parse_args(argv)
    plan = [(f"{mode}_{load}_{layout}{'_sched_fifo' if fifo else ''}{'' if latency is None else '_cpu_latency_0'}"
             f"{f'_round_{k + 1}' if args.rounds > 1 else ''}", load == "busy", layout,
             mode == "realtime_320", args.priority if fifo else 0, latency)
            for k in range(args.rounds) for mode, load, layout, fifo in PLAN for latency in (None, 0)
            if (not args.layout or layout in args.layout) and (not args.mode or mode in args.mode)]
    results = [run(*entry, args, args.domain_id + k) for k, entry in enumerate(plan)]
    for result in results:
        latency = result["image_to_command_ms"]
        driver = result["driver_image_to_command_ms"]
        print(f"\n{result['label']}: image -> command median {latency.get('median', float('nan')):.1f} ms, p99 "
              f"{latency.get('p99', float('nan')):.1f} ms (at the driver: {driver.get('median', float('nan')):.1f} / "
              f"{driver.get('p99', float('nan')):.1f} ms); frames {result['frames']}, dropped "
              f"{result['dropped_frames']}, tracking RMS {result['tracking_rms_px']} px, real-time factor "
              f"{result['real_time_factor']}")
        print(f"  {'stage':28s} {'median':>8s} {'p99':>8s} {'max':>8s} (ms)")
        for stage, figures in result["stages"].items():
            print(f"  {stage:28s} {figures['median']:8.2f} {figures['p99']:8.2f} {figures['max']:8.2f}")
        for node, ages in sorted(result["node_reports"].items()):
            print(f"  {node}: " + ", ".join(f"{k} {v}" for k, v in ages.items() if k.endswith("median")))
    write_atomically(args.json, json.dumps(json_ready({"runs": results}), indent=1))
    print(f"\nlatency_breakdown: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
