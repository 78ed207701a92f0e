"""builtin_interfaces/Time stamps as seconds and back, in one place."""
from __future__ import annotations

import time
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time


def stamp_to_seconds(stamp: Time) -> float:
    """Seconds of a builtin_interfaces/Time (or any object with ``sec`` and ``nanosec``)."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds: float) -> Time:
    """builtin_interfaces/Time of a non-negative time in seconds (nanosecond rounding)."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def age_s(clock, stamp_s: float) -> float:
    """Seconds from the stamp ``stamp_s`` to ``clock``'s now (a node's rclpy clock: sim time under
    ``use_sim_time``)."""
    return clock.now().nanoseconds * 1e-9 - stamp_s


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


class StageLatency:
    """A pipeline stage's latency, always on, over the last ``window`` outputs, reported on /diagnostics as
    median, p99 and max in ms:

    - ``<stage>_age_ms``: the age of each output at publication (the node's clock minus the image stamp it
      carries). Consecutive stages' ages give the breakdown: capture -> rectified (stereo_camera),
      -> features (feature_tracker), -> prediction (target_predictor), -> command (ibvs_controller),
      -> applied (the driver). In lockstep the clock stands still while the pipeline works, so these are 0;
    - ``<stage>_processing_ms``: the wall time from the callback's start to the publication (``started``, a
      ``time.perf_counter()``), which lockstep measures too: what the node itself adds, its input's
      transport excluded.
    """

    def __init__(self, stage: str, window: int = 300) -> None:
        self.stage = stage
        self._ages: deque[float] = deque(maxlen=window)
        self._processing: deque[float] = deque(maxlen=window)

    def add(self, age: float, started: float | None = None) -> None:
        """One output, ``age`` seconds after its image, its callback started at ``started`` (perf_counter)."""
        self._ages.append(max(age, 0.0))
        if started is not None:
            self._processing.append(time.perf_counter() - started)

    def values(self) -> dict[str, str]:
        """``<stage>_age_ms_*`` and ``<stage>_processing_ms_*`` (median, p99, max) of the window (empty before
        the first output)."""
        return _percentiles(f"{self.stage}_age_ms", self._ages) | \
            _percentiles(f"{self.stage}_processing_ms", self._processing)


def _percentiles(name: str, seconds: deque[float]) -> dict[str, str]:
    if not seconds:
        return {}
    ms = 1e3 * np.array(seconds)
    return {f"{name}_median": f"{np.median(ms):.2f}", f"{name}_p99": f"{np.percentile(ms, 99):.2f}",
            f"{name}_max": f"{ms.max():.2f}"}
