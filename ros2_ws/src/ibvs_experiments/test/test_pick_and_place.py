"""End to end: stereo IBVS picks the part and places it in the fixture (servoing on the fixture's marker),
through the real node graph (separate processes, DDS), lockstep sim with small images; no joint leaves
its limits."""
import argparse
import json
import subprocess
import sys

import pytest

from ibvs_experiments.pick_and_place import four_floats, joint_limit_parameters


def run_runner(ros_env, out, *arguments):
    """ibvs_pick_place with these arguments; its report (the run must exit 0)."""
    result = subprocess.run([sys.executable, "-m", "ibvs_experiments.pick_and_place", *arguments, "--out", str(out)],
                            env=ros_env, capture_output=True, text=True, timeout=600)
    assert (out / "report.json").is_file(), result.stdout + result.stderr
    assert result.returncode == 0, result.stdout + (out / "nodes.log").read_text()[-3000:]
    return json.loads((out / "report.json").read_text())


def test_stereo_pick_and_place_succeeds_in_lockstep_and_converges_fast(ros_env, tmp_path):
    """The fast static convergence of the adaptive gain (measured 1.8 s to 1.5 px held 0.3 s; was 5.7 s), with a
    bound loose enough for a loaded machine (lockstep: the figure does not depend on the load)."""
    report = run_runner(ros_env, tmp_path, "--small", "--renderer", "tiny", "--timeout", "40", "--wall-timeout", "400")
    assert report["success"] and report["final_state"] == "IDLE:done"
    assert report["ros_domain_id"] == int(ros_env["ROS_DOMAIN_ID"]), "the trial records the domain it ran in"
    assert report["joint_limit_violations"] == 0 and not report["unclean_stops"] and not report["dead_nodes"]
    assert report["convergence_time_s"] is not None and report["final_error_px"] < 1.5
    assert report["convergence_time_s"] < 3.0 and report["grasp_misalignment_mm"] < 1.5
    grips = report["states"].count("GRASP:grip")
    assert len(report["grip_misalignments_mm"]) == grips and \
        report["grip_misalignments_mm"][-1] == round(report["grasp_misalignment_mm"], 3)
    assert report["placement_error_mm"] <= 2.0 and report["placement_yaw_error_deg"] <= 2.0
    states = report["states"]
    assert states.index("SERVOING") < states.index("CONVERGED") < states.index("PLACE:servo")
    assert states[-1] == "IDLE:done"


def test_a_round_part_arriving_on_the_conveyor_is_waited_for_caught_and_placed(ros_env, tmp_path):
    """The paper's task on conveyor_arrival: the round part on the conveyor, EKF prediction with feed-forward. The
    first frame shows no part; the run starts anyway, the controller waits in LOST (a zero command) until the
    part is in view, then servoes, follows the part down, grips it while following and places it (ground
    truth: within 2 mm and 2 deg)."""
    report = run_runner(ros_env, tmp_path, "--scenario", "conveyor_arrival", "--estimator", "ekf", "--small",
                        "--renderer", "tiny", "--timeout", "40", "--wall-timeout", "400")
    assert report["success"] and report["final_state"] == "IDLE:done" and report["joint_limit_violations"] == 0
    states = report["states"]
    assert states.index("LOST") < states.index("SERVOING") < states.index("CONVERGED")
    assert report["convergence_time_s"] > 1.0 and report["grasp_misalignment_mm"] < 2.0
    assert report["grasp_time_s"] < 7.0 and report["grasp_attempts"] == 1
    assert report["placement_error_mm"] <= 2.0 and report["placement_yaw_error_deg"] <= 2.0


@pytest.mark.parametrize("firmware, banner", [("emulator", "firmware emulator:"), ("avr", "firmware sim:")])
def test_pick_and_place_runs_on_the_serial_driver_against_the_firmware(ros_env, tmp_path, firmware, banner):
    """Hardware in the loop: controller -> serial driver -> pty -> the Python firmware emulator, or the reference
    firmware's AVR build in simavr; images of the robot's pose from the camera twin. The whole task runs; the
    twin cannot carry the part, so placement is not checked. Realtime: on a loaded machine the task takes
    several times its ~35 s, hence the timeouts."""
    report = run_runner(ros_env, tmp_path, "--backend", "serial", "--firmware", firmware, "--small", "--timeout", "180",
                        "--wall-timeout", "400")
    assert report["backend"] == "serial" and report["firmware"] == firmware and not report["placement_checked"]
    assert report["final_state"] == "IDLE:done" and report["joint_limit_violations"] == 0
    assert report["final_error_px"] < 1.5 and not report["dead_nodes"] and not report["unclean_stops"]
    log = (tmp_path / "nodes.log").read_text()
    assert banner in log and "serial backend on" in log


def track(ros_env, tmp_path, estimator):
    """The paper's constant gain (0.8 1/s), whose lag is large enough to measure."""
    report = run_runner(ros_env, tmp_path / estimator, "--task", "track", "--scenario", "circular", "--small",
                        "--renderer", "tiny", "--estimator", estimator, "--duration", "7", "--gain", "0.8")
    assert report["joint_limit_violations"] == 0 and report["convergence_time_s"] is not None
    return report


def test_proportional_ibvs_lags_as_f_v_over_z_lambda_and_ekf_prediction_removes_the_lag(ros_env, tmp_path):
    plain = track(ros_env, tmp_path, "none")
    lag = plain["proportional_lag_px"]
    assert 20.0 < lag < 35.0
    assert 0.6 * lag < plain["tracking_rms_px"] < 1.3 * lag, plain["tracking_rms_px"]
    predicted = track(ros_env, tmp_path, "ekf")
    assert predicted["feedforward"] and predicted["tracking_rms_px"] < 0.3 * lag, predicted["tracking_rms_px"]
    assert any(s.get("estimator") == "ekf" for s in predicted["predictor_status"])


def test_a_trials_joint_limits_become_the_parameters_of_the_nodes_that_model_the_robot():
    limits = argparse.Namespace(joint_velocity_limits=four_floats("1.5,2,1,3"), joint_acceleration_limits=None)
    assert joint_limit_parameters(limits) == ("-p", "joint_velocity_limits:=[1.5, 2.0, 1.0, 3.0]")
    limits.joint_acceleration_limits = four_floats("6,8,10,12")
    assert joint_limit_parameters(limits)[2:] == ("-p", "joint_acceleration_limits:=[6.0, 8.0, 10.0, 12.0]")
    for text in ("1,2,3", "1,2,3,0", "1,2,x,4"):
        with pytest.raises((argparse.ArgumentTypeError, ValueError)):
            four_floats(text)
