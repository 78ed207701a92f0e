"""Benchmark of the target-motion estimators on synthetic table-plane paths (no ROS).

Prediction error 0.1 s ahead (30 Hz measurements, 0.5 mm noise, 12 s, with and without 20 % dropped
frames), on straight and curved paths and on the shipped line, which reverses at once every 3 s; on the
shipped random walk (random_walk.yaml's part, ten seeds, 20 s each) the error 0.1-0.3 s ahead and the
share of predictions within 2 mm (a blind grasp's horizon and tolerance); and the time of one update +
predict. Prints the figures and writes JSON (default results/estimators.json).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from ibvs_core.files import write_atomically
from ibvs_experiments.table1 import scenario_path
from scara_driver_sim.scenario import PartTrajectory, load_scenario
from target_predictor.estimators import ESTIMATORS, make_estimator

RANDOM_WALK = scenario_path("random_walk")
BLIND_HORIZONS = (0.1, 0.2, 0.3)
GRIP_TOLERANCE = 0.002

PERIOD, LOOK_AHEAD = 1.0 / 30.0, 0.1
REVERSING_LINE = PartTrajectory(load_scenario(scenario_path("linear")))
PATHS = {
    "linear": lambda t: np.array([0.25 + 0.03 * t, 0.2 + 0.01 * t]),
    "circular r=4cm": lambda t: np.array([0.27 + 0.04 * np.cos(0.75 * t), 0.22 + 0.04 * np.sin(0.75 * t)]),
    "circular r=2cm": lambda t: np.array([0.27 + 0.02 * np.cos(2.0 * t), 0.22 + 0.02 * np.sin(2.0 * t)]),
    "figure-eight": lambda t: np.array([0.27 + 0.04 * np.sin(0.6 * t), 0.22 + 0.02 * np.sin(1.2 * t)]),
    "line, reversing": lambda t: np.array(REVERSING_LINE.pose(t)[:2]),
}


def prediction_rms_mm(name: str, path, drop: float, seed: int = 0) -> float:
    """RMS error (mm) of the prediction LOOK_AHEAD ahead after a 2 s warm-up."""
    rng = np.random.default_rng(seed)
    estimator = make_estimator(name)
    errors = []
    for k in range(int(12.0 / PERIOD)):
        t = k * PERIOD
        if k and rng.random() < drop:
            continue
        estimator.update(t, path(t) + rng.normal(0.0, 0.0005, 2))
        if t > 2.0:
            errors.append(np.linalg.norm(estimator.predict(t + LOOK_AHEAD)[0] - path(t + LOOK_AHEAD)))
    return float(np.sqrt(np.mean(np.square(errors))) * 1e3)


def random_walk_prediction(name: str, seeds: int = 10) -> dict:
    """RMS error (mm) and share of predictions within GRIP_TOLERANCE, BLIND_HORIZONS ahead, on the shipped
    random walk (its part's exact path, 30 Hz, 0.5 mm noise, after a 2 s warm-up)."""
    scenario = load_scenario(RANDOM_WALK)
    errors: dict[float, list[float]] = {h: [] for h in BLIND_HORIZONS}
    for seed in range(seeds):
        path = PartTrajectory(dataclasses.replace(scenario, seed=seed))
        rng = np.random.default_rng(100 + seed)
        estimator = make_estimator(name)
        for k in range(int(20.0 / PERIOD)):
            t = k * PERIOD
            estimator.update(t, np.array(path.pose(t)[:2]) + rng.normal(0.0, 0.0005, 2))
            if t > 2.0:
                for horizon, values in errors.items():
                    values.append(float(np.linalg.norm(estimator.predict(t + horizon)[0]
                                                       - np.array(path.pose(t + horizon)[:2]))))
    return {f"{h:.1f} s": {"rms_mm": float(np.sqrt(np.mean(np.square(v))) * 1e3),
                           "within_2mm": float(np.mean(np.array(v) < GRIP_TOLERANCE))} for h, v in errors.items()}


def step_us(name: str, repeats: int = 2000) -> float:
    """Median time (us) of one update + one predict."""
    estimator = make_estimator(name)
    samples = np.empty(repeats)
    for k in range(repeats):
        point = PATHS["circular r=4cm"](k * PERIOD)
        start = time.perf_counter()
        estimator.update(k * PERIOD, point)
        estimator.predict(k * PERIOD + LOOK_AHEAD)
        samples[k] = time.perf_counter() - start
    return float(np.median(samples) * 1e6)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("results/estimators.json"))
    args = parser.parse_args()
    report: dict = {"prediction_rms_mm": {}, "step_us": {}}
    print(f"prediction error RMS 0.1 s ahead (mm); columns: {', '.join(ESTIMATORS)}")
    for label, path in PATHS.items():
        for drop in (0.0, 0.2):
            row = {name: prediction_rms_mm(name, path, drop) for name in ESTIMATORS}
            report["prediction_rms_mm"][f"{label}, drop {drop:.0%}"] = row
            print(f"  {label:15s} drop {drop:4.0%}: " + "  ".join(f"{row[n]:6.2f}" for n in ESTIMATORS))
    report["random_walk"] = {name: random_walk_prediction(name) for name in ESTIMATORS}
    print("random walk (random_walk.yaml, 10 seeds): RMS error (mm) / share within 2 mm, "
          + ", ".join(f"{h:.1f} s" for h in BLIND_HORIZONS) + " ahead")
    for name, row in report["random_walk"].items():
        cells = (f"{cell['rms_mm']:5.2f} / {cell['within_2mm']:4.0%}" for cell in row.values())
        print(f"  {name:5s} " + "   ".join(cells))
    for name in ESTIMATORS:
        report["step_us"][name] = step_us(name)
    print("update + predict: " + ", ".join(f"{n} {v:.0f} us" for n, v in report["step_us"].items()))
    write_atomically(args.json, json.dumps(report, indent=2))
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
