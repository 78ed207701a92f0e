"""``ibvs_summary``: the main job's short summary of one or more trial reports, as Markdown with one figure.

Reads the ``report.json`` of ``ibvs_pick_place`` runs and writes ``summary.md`` (one row a trial: task,
outcome, convergence time, final error, grasp time and misalignment, placement error, latency, joint-limit
violations) and
``summary.png`` (the servo's largest feature error against sim time, the task's states marked), and prints
the table. Exit code 1 when a report is missing or a trial did not succeed.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ibvs_core.files import write_atomically
from ibvs_tools.bag_tool import broken_at_gaps


def _figure(value: object, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def summary_rows(reports: Sequence[dict]) -> list[str]:
    """The Markdown table of the trials."""
    rows = ["| trial | outcome | converged (sim s) | final error (px) | part held (sim s) | misalignment at the "
            "grip (mm) | placed within (mm / deg) | image → command at the driver, median (ms) | joint-limit violations | "
            "wall (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for report in reports:
        placement = (f"{report['placement_error_mm']:.2f} / {report['placement_yaw_error_deg']:.2f}"
                     if "placement_error_mm" in report else "n/a")
        if report.get("placements", 1) > 1:
            placement += f" at placement {report['placements']} (first {report['first_placement_error_mm']:.2f} mm off)"
        latency = report.get("driver_image_to_command_ms", {}).get("median")
        rows.append(f"| {report['mode']} {report['task']}, {report['scenario']}, estimator {report.get('estimator')} | "
                    f"{'SUCCESS' if report['success'] else 'FAILED'} ({report.get('final_state', '')}) | "
                    f"{_figure(report.get('convergence_time_s'), '.2f')} | {_figure(report.get('final_error_px'), '.3f')} | "
                    f"{_figure(report.get('grasp_time_s'), '.2f')} | {_figure(report.get('grasp_misalignment_mm'), '.2f')} | "
                    f"{placement} | {_figure(latency, '.1f')} | {report.get('joint_limit_violations', 'n/a')} | "
                    f"{_figure(report.get('wall_time_s'), '.0f')} |")
    return rows


def state_marks(states: Sequence[Sequence], merge_s: float = 0.4) -> list[tuple[float, str]]:
    """Where to mark the task's states: one mark for the states entered within ``merge_s`` of each other."""
    marks: list[tuple[float, str]] = []
    for t, state in states:
        if t < 0.0:
            continue
        if marks and t - marks[-1][0] < merge_s:
            marks[-1] = (marks[-1][0], f"{marks[-1][1]}, {state}")
        else:
            marks.append((float(t), str(state)))
    return marks


def plot(reports: Sequence[dict], path: Path) -> None:
    """The largest feature error against sim time, one line a trial, the first trial's states marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(9, 4.2))
    for report in reports:
        series = report.get("series", {})
        if series.get("t"):
            axis.semilogy(*broken_at_gaps(series["t"], series["max_point_error_px"]),
                          label=f"{report['mode']} {report['scenario']}")
    top = axis.get_ylim()[1]
    for t, label in state_marks(reports[0].get("series", {}).get("states", []) if reports else []):
        axis.axvline(t, color="0.7", lw=0.8)
        axis.text(t, top, label, rotation=90, va="top", ha="right", fontsize=7, color="0.35")
    axis.set(xlabel="sim time since enable (s)", ylabel="largest feature error (px)",
             title="servo error during the pick and place (pick servo, then the place servo)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(loc="lower left")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="ibvs_summary", description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", type=Path, help="report.json files of ibvs_pick_place")
    parser.add_argument("--out", type=Path, default=Path("results/summary.md"))
    args = parser.parse_args(argv)
    missing = [str(path) for path in args.reports if not path.is_file()]
    if missing:
        print(f"ibvs_summary: no report at {missing}", file=sys.stderr)
        return 1
    reports = [json.loads(path.read_text()) for path in args.reports]
    figure = args.out.with_suffix(".png")
    figure.parent.mkdir(parents=True, exist_ok=True)
    plot(reports, figure)
    rows = summary_rows(reports)
    write_atomically(args.out, "# Main job summary\n\n" + "\n".join(rows) + f"\n\n![servo error]({figure.name})\n")
    print("\n".join(rows))
    print(f"summary: {args.out}, figure {figure}")
    return 0 if all(report["success"] for report in reports) else 1


if __name__ == "__main__":
    sys.exit(main())
