"""CPU affinity and SCHED_FIFO for the product's processes."""
import os
import sys

import pytest

from ibvs_common.processes import ManagedProcess
from ibvs_common.scheduling import Scheduling, SchedulingError


def test_requests_are_checked_and_merged():
    with pytest.raises(SchedulingError):
        Scheduling(realtime_priority=100)
    with pytest.raises(SchedulingError):
        Scheduling(cpus=(-1,))
    assert Scheduling().is_default and not Scheduling(cpus=(0,)).is_default
    merged = Scheduling((1,), 5).merged(Scheduling((0,), 10))
    assert merged == Scheduling((0, 1), 10)


def test_a_child_runs_on_its_cores_under_sched_fifo_or_the_refusal_says_why():
    scheduling = Scheduling(cpus=(0,), realtime_priority=5)
    command = [sys.executable, "-c", "import time; time.sleep(20)"]
    if os.geteuid() != 0:
        with pytest.raises(SchedulingError, match="CAP_SYS_NICE"):
            ManagedProcess("child", command, os.environ, scheduling=scheduling)
        return
    child = ManagedProcess("child", command, os.environ, scheduling=scheduling)
    try:
        assert os.sched_getaffinity(child.pid) == {0}
        assert os.sched_getscheduler(child.pid) == os.SCHED_FIFO
        assert os.sched_getparam(child.pid).sched_priority == 5
    finally:
        child.stop()
    with pytest.raises(SchedulingError, match="cannot pin"):
        ManagedProcess("child", command, os.environ, scheduling=Scheduling(cpus=(4096,)))
