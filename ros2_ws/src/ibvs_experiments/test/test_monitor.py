"""What the runner records of a trial: state changes timed by their frame (not by the last joint state), and
the loop's timing from the nodes' diagnostics."""
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ibvs_common.stamps import seconds_to_stamp
from ibvs_experiments.pick_and_place import Monitor, loop_timing

pytestmark = pytest.mark.ros


def stamped(message, t):
    message.header.stamp = seconds_to_stamp(t)
    return message


def test_a_state_change_is_timed_by_its_frames_command_not_by_a_later_joint_state(probe):
    monitor = Monitor(probe)
    monitor._on_joints(stamped(JointState(position=[0.0] * 4), 0.9))
    monitor._on_status(String(data="IDLE"))
    monitor._on_command(stamped(JointState(velocity=[0.0] * 4), 1.0))
    monitor._on_joints(stamped(JointState(position=[0.0] * 4), 1.01))
    monitor._on_joints(stamped(JointState(position=[0.0] * 4), 1.02))
    monitor._on_status(String(data="SERVOING"))
    monitor._on_status(String(data="SERVOING"))
    assert monitor.status == [(0.9, "IDLE"), (1.0, "SERVOING")]
    assert monitor.time_of("SERVOING") == 1.0 and monitor.sim_time == 1.02


def test_the_loop_timing_takes_the_drivers_own_image_to_command_from_its_diagnostics(probe):
    monitor = Monitor(probe)
    values = {"image_to_command_age_ms_median": "12.59", "image_to_command_age_ms_p99": "16.78",
              "image_to_command_age_ms_max": "63.19", "frames_unanswered": "3", "real_time_factor": "0.91"}
    monitor._on_diagnostics(DiagnosticArray(status=[DiagnosticStatus(
        name="scara_driver: driver", values=[KeyValue(key=k, value=v) for k, v in values.items()])]))
    timing = loop_timing(monitor)
    assert timing["driver_image_to_command_ms"] == {"median": 12.59, "p99": 16.78, "max": 63.19}
    assert timing["driver_frames_unanswered"] == 3
    assert timing["real_time_factor"] == 0.91 and "latency_ms" not in timing
