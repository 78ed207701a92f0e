"""Where a process runs and how urgently: CPU affinity and Linux's ``SCHED_FIFO`` real-time policy.

A node of the loop that shares its core with another busy process waits for the scheduler's time slice
(milliseconds) whenever both are runnable. ``realtime_priority`` (1-99) runs it under ``SCHED_FIFO``: it
preempts every normal process the moment it has work, and the kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) still leaves the rest of the machine some time.
It needs ``CAP_SYS_NICE`` (root, or an ``rtprio`` limit in ``/etc/security/limits.conf``). ``cpus`` pins the
process to those cores. Both are set on the child right after it starts, before it creates its threads,
which inherit them.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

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
