"""The Table 1 benchmark end to end on one short trial: report, JSON fields and figure are written, and the
same trial run again gives the same figures (lockstep, the sim held until the pipeline is up)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

JSON_FIELDS = {"case", "scenario", "seed", "success", "convergence_time_s", "band_px", "tracking_rms_px",
               "tracking_max_px", "initial_camera_linear_speed_m_s", "initial_camera_angular_speed_rad_s",
               "joint_limit_violations", "proportional_lag_px", "time_optimal_bound_s", "wall_time_s", "verge_angle"}
REPRODUCED = ("convergence_time_s", "band_px", "tracking_rms_px", "tracking_max_px", "initial_camera_linear_speed_m_s",
              "initial_camera_angular_speed_rad_s")


def run_table1(ros_env, out):
    return subprocess.run([sys.executable, "-m", "ibvs_experiments.table1", "--case", "stereo_ekf", "--scenario",
                           "circular", "--seed", "3", "--duration", "3", "--verge-angle", "0", "--out", str(out)],
                          env=ros_env, capture_output=True, text=True, timeout=600)


def test_one_trial_writes_report_json_and_figure_and_a_second_run_gives_the_same_figures(ros_env, tmp_path):
    result = run_table1(ros_env, tmp_path / "first")
    out = tmp_path / "first"
    assert (out / "table1.json").is_file(), result.stdout[-2000:] + result.stderr[-2000:]
    data = json.loads((out / "table1.json").read_text())
    run = data["runs"][0]
    assert JSON_FIELDS <= set(run) and run["seed"] == 3 and data["duration_s"] == 3.0
    assert run["joint_limit_violations"] == 0 and run["initial_camera_linear_speed_m_s"] > 0.0
    report = (out / "table1.md").read_text()
    assert "| stereo IBVS + EKF |" in report and "![circular](table1_circular.png)" in report
    assert (out / "table1_circular.png").stat().st_size > 30_000
    assert "1/1 stereo_ekf on circular, seed 3" in result.stdout
    again = run_table1(ros_env, tmp_path / "second")
    assert again.returncode == result.returncode, again.stdout[-2000:]
    rerun = json.loads((tmp_path / "second" / "table1.json").read_text())["runs"][0]
    for key in REPRODUCED:
        assert rerun[key] == run[key], (key, run[key], rerun[key])
    first = json.loads(Path(run["report"]).read_text())["series"]
    second = json.loads(Path(rerun["report"]).read_text())["series"]
    assert first["max_point_error_px"] == second["max_point_error_px"] and first["t"] == second["t"]


def test_a_scenario_file_keeps_its_camera_and_shipped_scenarios_get_the_table_noise(tmp_path):
    from ibvs_experiments.table1 import SHIPPED_NOISE_STD, _stat, scenario_path, trial_scenario

    own = tmp_path / "mine.yaml"
    own.write_text("name: mine\ncamera: {noise_std: 4.0, verge_angle: 0.05}\n")
    assert trial_scenario(own, 7, None, None)["camera"] == {"noise_std": 4.0, "verge_angle": 0.05}
    assert trial_scenario(own, 7, 0.1, 2.0)["camera"] == {"noise_std": 2.0, "verge_angle": 0.1}
    shipped = trial_scenario(scenario_path("circular"), 3, None, None)
    assert shipped["seed"] == 3 and shipped["camera"]["noise_std"] == SHIPPED_NOISE_STD
    assert _stat([3.0, 1.0, 2.0]) == "2.00 (1.00-3.00)" and _stat([]) == "n/a" and _stat([None]) == "n/a"
    assert _stat([3.0, 1.0, 2.0, None, float("nan")]) == "2.00 (1.00-3.00), 3 of 5", "the seeds without a value"
    assert _stat([1.5, None]) == "1.50, 1 of 2"


def test_the_table_counts_a_poor_tracker_as_a_failure_and_reports_grasp_times(tmp_path):
    from ibvs_experiments.table1 import markdown_report, run_summary, table_parser

    out = tmp_path / "run"
    (out / "grasp").mkdir(parents=True)
    (out / "circular.yaml").write_text("name: circular\n")
    t = [k / 30.0 for k in range(300)]
    lagging = {"t": t, "max_point_error_px": [100.0] + [16.0] * 299, "mean_point_error_px": [90.0] + [15.0] * 299}
    (out / "report.json").write_text(json.dumps({"series": lagging, "joint_limit_violations": 0, "final_state": "CONVERGED"}))
    (out / "grasp" / "report.json").write_text(json.dumps({"grasp_time_s": 2.4, "success": True,
                                                           "grasp_misalignment_mm": 0.5}))
    summary = run_summary("stereo_ekf", "circular", 0, out, 1.5, 3.0)
    assert summary["tracking_rms_px"] > 3.0 and not summary["success"], "15 px of tracking is not a success"
    assert summary["grasp_time_s"] == 2.4 and summary["grasp_success"]
    assert run_summary("stereo_ekf", "circular", 0, out, 1.5, 20.0)["success"]
    args = table_parser().parse_args(["--case", "stereo_ekf"])
    report = markdown_report([summary | {"duration_s": 10.0}], args, 60.0)
    row = next(line for line in report.splitlines() if line.startswith("| stereo IBVS + EKF |"))
    assert "| 2.40 | 1/1 |" in row and "| 0/1 |" in row


def test_report_only_leaves_out_the_trials_it_does_not_find_and_never_runs_one(tmp_path, monkeypatch, capsys):
    from ibvs_experiments import table1

    monkeypatch.setattr(table1, "run_one", lambda *args: pytest.fail("--report-only ran a trial"))
    code = table1.main(["--report-only", "--case", "stereo", "--scenario", "circular", "--seed", "0", "--seed", "1",
                        "--verge-angle", "0", "--out", str(tmp_path)])
    assert code == 1 and "2 of 2 trials are not in" in capsys.readouterr().err
    assert json.loads((tmp_path / "table1.json").read_text())["runs"] == []
