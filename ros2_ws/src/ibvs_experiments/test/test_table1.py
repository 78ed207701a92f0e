"""The Table 1 benchmark end to end on one short trial: report, JSON fields and figure are written."""
import json
import subprocess
import sys

JSON_FIELDS = {"case", "scenario", "seed", "success", "convergence_time_s", "band_px", "tracking_rms_px",
               "tracking_max_px", "initial_camera_linear_speed_m_s", "initial_camera_angular_speed_rad_s",
               "joint_limit_violations", "proportional_lag_px", "time_optimal_bound_s", "wall_time_s"}


def test_one_trial_writes_report_json_and_figure(ros_env, tmp_path):
    result = subprocess.run([sys.executable, "-m", "ibvs_experiments.table1", "--case", "stereo_ekf", "--scenario",
                             "circular", "--seed", "3", "--duration", "5", "--out", str(tmp_path)],
                            env=ros_env, capture_output=True, text=True, timeout=600)
    assert (tmp_path / "table1.json").is_file(), result.stdout[-2000:] + result.stderr[-2000:]
    data = json.loads((tmp_path / "table1.json").read_text())
    run = data["runs"][0]
    assert JSON_FIELDS <= set(run) and run["seed"] == 3 and data["duration_s"] == 5.0
    assert run["joint_limit_violations"] == 0 and run["initial_camera_linear_speed_m_s"] > 0.0
    report = (tmp_path / "table1.md").read_text()
    assert "| stereo IBVS + EKF |" in report and "![circular](table1_circular.png)" in report
    assert (tmp_path / "table1_circular.png").stat().st_size > 30_000
    assert "1/1 stereo_ekf on circular, seed 3" in result.stdout
