"""Stamps as seconds, the smoothed latency of the actuation horizon and the stage latencies of /diagnostics."""
import pytest

from ibvs_common.stamps import LatencyEstimate, StageLatency, seconds_to_stamp, stamp_to_seconds


def test_stamps_round_trip_to_the_nanosecond():
    assert stamp_to_seconds(seconds_to_stamp(12.345678901)) == pytest.approx(12.345678901, abs=1e-9)


def test_the_latency_estimate_is_smoothed_and_a_jump_of_the_clock_is_clamped():
    latency = LatencyEstimate(smoothing=0.5, max_latency=1.0)
    for _ in range(30):
        latency.add(0.02)
    assert latency.value == pytest.approx(0.02)
    latency.add(100.0)
    assert latency.value == pytest.approx(0.51)
    latency.add(-5.0)
    assert latency.value == pytest.approx(0.255)


def test_a_stage_reports_the_median_p99_and_max_age_of_its_last_outputs():
    stage = StageLatency("features", window=100)
    assert stage.values() == {}
    for k in range(200):
        stage.add((k % 100 + 1) * 1e-3)
    values = stage.values()
    assert values["features_age_ms_median"] == "50.50" and values["features_age_ms_max"] == "100.00"
    assert float(values["features_age_ms_p99"]) == pytest.approx(99.01)
    assert not any("processing" in key for key in values)


def test_a_stage_reports_the_wall_time_from_its_callback_start_to_the_output(monkeypatch):
    clock = iter([10.004, 20.010])
    monkeypatch.setattr("ibvs_common.stamps.time.perf_counter", lambda: next(clock))
    stage = StageLatency("prediction")
    stage.add(0.0, started=10.0)
    stage.add(0.0, started=20.0)
    values = stage.values()
    assert values["prediction_processing_ms_median"] == "7.00"
    assert values["prediction_processing_ms_max"] == "10.00"
    assert values["prediction_age_ms_max"] == "0.00"
