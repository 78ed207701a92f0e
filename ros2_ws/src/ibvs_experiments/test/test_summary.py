"""The main job's summary: one row a trial, a figure, and an exit code that reports a failed trial."""
import json

from ibvs_experiments.summary import main, state_marks


def report(success=True):
    return {"mode": "stereo", "task": "pick_place", "scenario": "static_aruco.yaml", "success": success,
            "final_state": "IDLE:done" if success else "FAULT:bad input", "convergence_time_s": 7.3,
            "final_error_px": 0.894, "estimator": "ekf", "grasp_time_s": 2.43, "grasp_misalignment_mm": 0.28,
            "placement_error_mm": 0.43, "placement_yaw_error_deg": 0.1,
            "driver_image_to_command_ms": {"median": 19.1}, "latency_ms": {"median": 16.2},
            "joint_limit_violations": 0, "wall_time_s": 63.0,
            "series": {"t": [0.0, 0.1, 0.2, 5.0, 5.1], "max_point_error_px": [100.0, 50.0, 1.0, 10.0, 2.0],
                       "states": [[-0.5, "IDLE"], [0.0, "SERVOING"], [0.2, "CONVERGED"], [0.25, "GRASP:descend"]]}}


def test_the_summary_has_a_row_and_a_figure_and_exit_code_0(tmp_path, capsys):
    path = tmp_path / "report.json"
    path.write_text(json.dumps(report()))
    assert main([str(path), "--out", str(tmp_path / "summary.md")]) == 0
    text = (tmp_path / "summary.md").read_text()
    assert "| stereo pick_place, static_aruco.yaml, estimator ekf | SUCCESS (IDLE:done) | 7.30 | 0.894 | 2.43 | 0.28 | " \
        "0.43 / 0.10 | 19.1 | 0 | 63 |" in text
    assert "![servo error](summary.png)" in text and (tmp_path / "summary.png").stat().st_size > 10_000


def test_a_part_placed_again_after_the_place_check_says_so(tmp_path):
    path = tmp_path / "report.json"
    path.write_text(json.dumps(report() | {"placements": 2, "first_placement_error_mm": 1.57}))
    assert main([str(path), "--out", str(tmp_path / "summary.md")]) == 0
    assert "| 0.43 / 0.10 at placement 2 (first 1.57 mm off) |" in (tmp_path / "summary.md").read_text()


def test_a_failed_trial_or_a_missing_report_fails_the_summary(tmp_path):
    path = tmp_path / "report.json"
    path.write_text(json.dumps(report(success=False)))
    assert main([str(path), "--out", str(tmp_path / "summary.md")]) == 1
    assert "FAILED (FAULT:bad input)" in (tmp_path / "summary.md").read_text()
    assert main([str(tmp_path / "absent.json"), "--out", str(tmp_path / "s.md")]) == 1


def test_states_entered_together_share_one_mark_and_earlier_ones_are_left_out():
    assert state_marks([[-1.0, "IDLE"], [0.0, "SERVOING"], [7.3, "CONVERGED"], [7.31, "GRASP:descend"]]) == \
        [(0.0, "SERVOING"), (7.3, "CONVERGED, GRASP:descend")]
