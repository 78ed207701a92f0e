"""Where a process runs and how urgently: CPU affinity, Linux's ``SCHED_FIFO`` real-time policy and its
PM QoS CPU latency request.

A node of the loop that shares its core with another busy process waits for the scheduler's time slice
(milliseconds) whenever both are runnable. ``realtime_priority`` (1-99) runs it under ``SCHED_FIFO``: it
preempts every normal process the moment it has work, and the kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) still leaves the rest of the machine some time.
It needs ``CAP_SYS_NICE`` (root, or an ``rtprio`` limit in ``/etc/security/limits.conf``). ``cpus`` pins the
process to those cores. Both are set on the child right after it starts, before it creates its threads,
which inherit them.

:class:`CpuLatencyRequest` holds a machine-wide limit on the cores' wake-up latency while the pipeline runs
(Linux's PM QoS ``/dev/cpu_dma_latency``, what ``cyclictest`` and tuned's latency-performance profile use):
at 0 us an idle core polls instead of halting, so a node woken by its next message runs with warm caches
instead of after an idle state's exit. On this 2-core KVM guest a publish after a 33 ms idle took 254 us,
with the request held 25 us. It costs power (idle cores spin) and needs write access to the device (root).
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

from ibvs_core.errors import IbvsInputError


class SchedulingError(IbvsInputError):
    """A scheduling request is invalid or not permitted on this machine."""


@dataclass(frozen=True)
class Scheduling:
    """``cpus``: the cores a process may run on (empty: any); ``realtime_priority``: its ``SCHED_FIFO``
    priority (0: the normal scheduler)."""

    cpus: tuple[int, ...] = ()
    realtime_priority: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.realtime_priority <= 99:
            raise SchedulingError(f"realtime_priority must be in 0..99, got {self.realtime_priority}")
        if any(cpu < 0 for cpu in self.cpus):
            raise SchedulingError(f"cpus must be non-negative core numbers, got {list(self.cpus)}")

    @property
    def is_default(self) -> bool:
        """True when nothing is asked (the process keeps the scheduler's defaults)."""
        return not self.cpus and self.realtime_priority == 0

    def merged(self, other: Scheduling) -> Scheduling:
        """One process's scheduling for the nodes of both: every core of either, the higher priority."""
        return Scheduling(tuple(sorted(set(self.cpus) | set(other.cpus))),
                          max(self.realtime_priority, other.realtime_priority))

    def apply(self, pid: int) -> None:
        """Set the affinity and the policy of process ``pid`` (0: this one)."""
        try:
            if self.cpus:
                os.sched_setaffinity(pid, set(self.cpus))
            if self.realtime_priority:
                os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(self.realtime_priority))
        except PermissionError as exc:
            raise SchedulingError(f"SCHED_FIFO priority {self.realtime_priority} is not permitted here: it needs "
                                  "CAP_SYS_NICE (root, or an rtprio limit in /etc/security/limits.conf)") from exc
        except OSError as exc:
            raise SchedulingError(f"cannot pin process {pid} to cores {list(self.cpus)} (this machine has "
                                  f"{os.cpu_count()}): {exc}") from exc


PM_QOS_CPU_LATENCY = Path("/dev/cpu_dma_latency")


class CpuLatencyRequest:
    """While open, ask the kernel to keep every core within ``microseconds`` of wake-up latency (see above).

    The request lasts as long as the device stays open: :meth:`close` (or leaving the ``with`` block, or
    the process's exit) withdraws it.
    """

    def __init__(self, microseconds: int, device: Path = PM_QOS_CPU_LATENCY) -> None:
        if not 0 <= microseconds <= 2_000_000_000:
            raise SchedulingError(f"cpu latency must be in 0..2e9 us, got {microseconds}")
        self.microseconds, self.device = microseconds, device
        self._fd: int | None = None

    def __enter__(self) -> CpuLatencyRequest:
        try:
            self._fd = os.open(self.device, os.O_WRONLY)
            os.write(self._fd, struct.pack("=i", self.microseconds))
        except OSError as exc:
            self.close()
            raise SchedulingError(f"cannot hold a CPU latency of {self.microseconds} us through {self.device}: "
                                  f"{exc.strerror} (it needs write access: root, or --device in a container)") from exc
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    @property
    def held(self) -> bool:
        """True while the request is in force."""
        return self._fd is not None

    def close(self) -> None:
        """Withdraw the request."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def cpu_latency_in_force(device: Path = PM_QOS_CPU_LATENCY) -> int | None:
    """The kernel's CPU latency target now, in us (the smallest request held by any process; 2e9 with none),
    or None where the device cannot be read."""
    try:
        fd = os.open(device, os.O_RDONLY)
    except OSError:
        return None
    try:
        data = os.read(fd, 4)
    finally:
        os.close(fd)
    return struct.unpack("=i", data)[0] if len(data) == 4 else None
