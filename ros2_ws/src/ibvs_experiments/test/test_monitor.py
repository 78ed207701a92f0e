"""What the runner records of a trial: state changes timed by their frame, not by the last joint state."""
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ibvs_common.stamps import seconds_to_stamp
from ibvs_experiments.pick_and_place import Monitor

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
