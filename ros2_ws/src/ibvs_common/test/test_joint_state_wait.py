import numpy as np
import pytest

from ibvs_common.graph import wait_until
from ibvs_common.joint_state_wait import JointStateWait
from scara_description.joint_history import JointHistory

pytestmark = pytest.mark.ros


def test_frames_wait_in_order_for_the_joint_state_of_their_stamp(probe):
    history, processed = JointHistory(), []
    frames = JointStateWait(probe, history, 5.0, processed.append)
    history.add(0.9, np.zeros(4), np.zeros(4))
    frames.add(0.9, "covered")
    frames.add(1.0, "first")
    frames.add(1.1, "second")
    assert processed == ["covered"], "a frame ahead of the joint states waits, and so do the ones after it"
    history.add(1.0, np.ones(4), np.zeros(4))
    frames.flush()
    assert processed == ["covered", "first"]
    history.add(1.2, np.ones(4), np.zeros(4))
    frames.flush()
    assert processed == ["covered", "first", "second"] and (frames.waited, frames.expired) == (2, 0)


def test_a_frame_whose_joint_state_never_comes_is_processed_after_the_wait(probe):
    history, processed = JointHistory(), []
    frames = JointStateWait(probe, history, 0.05, processed.append)
    frames.add(2.0, "alone")
    assert processed == []
    assert wait_until(probe, lambda: processed == ["alone"], 5.0), "the timer hands it on"
    assert (frames.waited, frames.expired) == (1, 1)
