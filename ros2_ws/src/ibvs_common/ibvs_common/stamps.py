"""builtin_interfaces/Time stamps as seconds and back, in one place."""
from __future__ import annotations

from builtin_interfaces.msg import Time


def stamp_to_seconds(stamp: Time) -> float:
    """Seconds of a builtin_interfaces/Time (or any object with ``sec`` and ``nanosec``)."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds: float) -> Time:
    """builtin_interfaces/Time of a non-negative time in seconds (nanosecond rounding)."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def stamp_key(stamp: Time) -> tuple[int, int]:
    """A hashable, exact form of a stamp (for matching messages of one frame)."""
    return stamp.sec, stamp.nanosec


class LatencyEstimate:
    """An exponentially smoothed latency (s) from (receive time - stamp) samples, each clamped to
    ``[0, max_latency]`` (a clock jump or a stale message must not drag the estimate away)."""

    def __init__(self, smoothing: float = 0.05, max_latency: float = 1.0) -> None:
        self.smoothing, self.max_latency = smoothing, max_latency
        self.value = 0.0

    def add(self, age: float) -> None:
        """Fold in one sample."""
        self.value += self.smoothing * (min(max(age, 0.0), self.max_latency) - self.value)
