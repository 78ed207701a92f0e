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


def test_the_drawn_law_is_the_one_that_runs_a_constant_gain_or_the_adaptive_one_about_the_shipped_gain():
    rng = np.random.default_rng(3)
    laws = [safety_trials.random_law(rng) for _ in range(200)]
    constant = [law for law in laws if not law.adaptive_gain]
    adaptive = [law for law in laws if law.adaptive_gain]
    assert 60 < len(constant) < 140 and len(adaptive) == 200 - len(constant)
    for law in constant:
        assert 0.3 <= law.gain <= 3.0 and law.gain_for(0.0) == law.gain_for(500.0) == law.gain
    for law in adaptive:
        assert 4.0 <= law.gain_for(0.0) <= 12.0
        assert law.gain_at_infinity <= law.gain_for(500.0) <= law.gain_at_zero
    assert min(law.gain_at_zero for law in adaptive) < 8.0 < max(law.gain_at_zero for law in adaptive)
    assert safety_trials.law_name(constant[0]).startswith("constant ")


def test_a_watchdog_that_never_trips_is_counted_as_missed_and_a_working_one_stops_in_its_braking_time(tmp_path,
                                                                                                     monkeypatch):
    working = [safety_trials.run_trial(seed, 4.0, tmp_path) for seed in (100, 102)]
    assert all(r.watchdog_checks == 1 and r.watchdog_misses == 0 for r in working)
    assert all(r.stopped_after_s is not None and r.stopped_after_s < 0.5 for r in working)
    gate_class = safety_trials.SafetyGate
    monkeypatch.setattr(safety_trials, "SafetyGate", lambda limits, watchdog_timeout, max_command_age:
                        gate_class(limits, watchdog_timeout=1e6, max_command_age=max_command_age))
    broken = [safety_trials.run_trial(seed, 4.0, tmp_path) for seed in (100, 102)]
    assert sum(r.watchdog_misses for r in broken) == 2 and all(r.stopped_after_s is None for r in broken)
