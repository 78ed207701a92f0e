"""The node runner's executor choice and its profiling hook."""
import os
import signal
import subprocess
import sys

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from ibvs_common.node_runner import (
    EXECUTOR_VARIABLE,
    PROFILE_DIR_VARIABLE,
    make_executor,
    participant_creation_lock,
)
from ibvs_core.errors import IbvsInputError
from ibvs_testing import wait_until


def test_the_events_executor_is_the_default_and_single_or_a_bad_name_are_honoured(monkeypatch):
    rclpy.init()
    try:
        monkeypatch.delenv(EXECUTOR_VARIABLE, raising=False)
        executor = make_executor()
        assert type(executor).__name__ == "EventsExecutor"
        executor.shutdown()
        monkeypatch.setenv(EXECUTOR_VARIABLE, "single")
        executor = make_executor()
        assert isinstance(executor, SingleThreadedExecutor)
        executor.shutdown()
        monkeypatch.setenv(EXECUTOR_VARIABLE, "multi")
        with pytest.raises(IbvsInputError, match="events"):
            make_executor()
    finally:
        rclpy.shutdown()


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_node_answers_a_message_under_either_executor_and_writes_its_profile(ros_env, probe, tmp_path,
                                                                              executor):
    """A relay node under the runner: a message in, its copy out, a clean stop on SIGINT and a profile."""
    relay = ("from std_msgs.msg import String\nfrom rclpy.node import Node\nfrom ibvs_common.node_runner import run_node\n"
             "class Relay(Node):\n    def __init__(self):\n        super().__init__('relay')\n"
             "        pub = self.create_publisher(String, 'out', 10)\n"
             "        self.create_subscription(String, 'in', lambda m: pub.publish(String(data=m.data + '!')), 10)\n"
             "raise SystemExit(run_node(Relay))\n")
    env = {**ros_env, EXECUTOR_VARIABLE: executor, PROFILE_DIR_VARIABLE: str(tmp_path)}
    process = subprocess.Popen([sys.executable, "-c", relay], env=env)
    try:
        answers = []
        probe.create_subscription(String, "out", lambda m: answers.append(m.data), 10)
        publisher = probe.create_publisher(String, "in", 10)
        assert wait_until(probe, lambda: publisher.get_subscription_count() > 0 and probe.count_publishers("out") > 0,
                          30.0)
        publisher.publish(String(data="frame"))
        assert wait_until(probe, lambda: bool(answers), 10.0), "no answer from the relay"
        assert answers == ["frame!"]
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0
    assert [p.name.split(".")[0] for p in tmp_path.glob("*.prof")] == ["relay"]
    assert os.path.getsize(next(tmp_path.glob("*.prof"))) > 0


def test_participant_creation_is_serialized_by_the_lock_and_a_stuck_holder_only_delays_it(tmp_path):
    import threading
    import time

    lock = tmp_path / "participant.lock"
    events = []

    def second_process():
        with participant_creation_lock(lock, timeout_s=5.0) as acquired:
            events.append(("second in", acquired, time.monotonic()))

    with participant_creation_lock(lock) as acquired:
        assert acquired
        other = threading.Thread(target=second_process)
        other.start()
        time.sleep(0.2)
        assert not events, "a second creator waits while the first holds the lock"
        released = time.monotonic()
    other.join(5.0)
    assert events and events[0][1] and events[0][2] >= released
    with participant_creation_lock(lock):
        started = time.monotonic()
        with participant_creation_lock(lock, timeout_s=0.1) as acquired:
            assert not acquired and time.monotonic() - started >= 0.1, "gives up after its timeout, and goes on"
    with participant_creation_lock(tmp_path / "missing" / "participant.lock") as acquired:
        assert not acquired, "a lock file that cannot be opened does not stop a node from starting"
