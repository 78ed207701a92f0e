"""CPU affinity, SCHED_FIFO and the CPU latency request for the product's processes."""
import os
import struct
import sys

import pytest

from ibvs_common.processes import ManagedProcess
from ibvs_common.scheduling import (
    PM_QOS_CPU_LATENCY,
    CpuLatencyRequest,
    Scheduling,
    SchedulingError,
    cpu_latency_in_force,
)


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


def test_a_cpu_latency_request_is_written_held_and_withdrawn(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    with CpuLatencyRequest(7, device) as request:
        assert request.held
    assert not request.held and struct.unpack("=i", device.read_bytes()) == (7,) and cpu_latency_in_force(device) == 7
    with pytest.raises(SchedulingError, match="write access"):
        CpuLatencyRequest(0, tmp_path / "missing").__enter__()
    with pytest.raises(SchedulingError):
        CpuLatencyRequest(-1)


@pytest.mark.skipif(not os.access(PM_QOS_CPU_LATENCY, os.W_OK), reason="no write access to /dev/cpu_dma_latency")
def test_the_kernel_keeps_the_request_while_it_is_held():
    before = cpu_latency_in_force()
    with CpuLatencyRequest(0):
        assert cpu_latency_in_force() == 0
    assert cpu_latency_in_force() == before
