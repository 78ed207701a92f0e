"""Randomized safety trials, short form: the counters are right on a few trials and catch a broken gate."""
import json

import numpy as np

from ibvs_experiments import safety_trials
from scara_driver_sim.safety import SafetyGate


def test_a_few_trials_find_no_violation_and_write_their_summary(tmp_path):
    assert safety_trials.main(["--trials", "4", "--seed", "100", "--duration", "4", "--json",
                               str(tmp_path / "s.json")]) == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["trials"] == 4 and summary["position_violations"] == summary["velocity_violations"] == 0
    assert summary["crashes"] == 0 and summary["faulty_trials"] == []


def test_the_trials_count_violations_when_the_gate_lets_everything_through(tmp_path, monkeypatch):
    monkeypatch.setattr(SafetyGate, "output", lambda self, q, now, period: self._command * 50.0)
    results = [safety_trials.run_trial(seed, 3.0, tmp_path) for seed in range(100, 104)]
    assert sum(r.velocity_violations + r.position_violations for r in results) > 0
    assert all(not r.crashed for r in results), [r.crashed for r in results]
    errors = [r.final_error_px for r in results if r.final_error_px is not None]
    assert errors and np.isfinite(errors).all(), "the trials that servoed report a finite final error"
