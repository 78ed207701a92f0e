"""Recent joint states by stamp, so that a frame's camera pose is the one at its image stamp (no ROS)."""
from __future__ import annotations

from bisect import bisect_left
from collections import deque

import numpy as np


class JointHistory:
    """Recent joint states by stamp: interpolated between samples, extrapolated by the last velocity."""

    def __init__(self, horizon: float = 2.0, max_extrapolation: float = 0.25) -> None:
        self.horizon, self.max_extrapolation = horizon, max_extrapolation
        self._samples: deque[tuple[float, np.ndarray, np.ndarray]] = deque()

    def add(self, t: float, q: np.ndarray, qdot: np.ndarray) -> None:
        """Store the joint state stamped ``t`` (an older stamp than the last restarts the history)."""
        if self._samples and t < self._samples[-1][0]:
            self._samples.clear()
        self._samples.append((t, np.asarray(q, float), np.asarray(qdot, float)))
        while self._samples and self._samples[0][0] < t - self.horizon:
            self._samples.popleft()

    def covers(self, t: float) -> bool:
        """Whether a joint state stamped at or after ``t`` has arrived (``at(t)`` interpolates, no guess)."""
        return bool(self._samples) and self._samples[-1][0] >= t

    def at(self, t: float) -> np.ndarray | None:
        """Joint positions at ``t``; None outside the history (before it, or too far after its end)."""
        if not self._samples:
            return None
        times = [s[0] for s in self._samples]
        if t < times[0] or t > times[-1] + self.max_extrapolation:
            return None
        index = bisect_left(times, t)
        if index >= len(times):
            t_last, q_last, qdot_last = self._samples[-1]
            return q_last + qdot_last * (t - t_last)
        t1, q1, _ = self._samples[index]
        if index == 0 or t1 == t:
            return q1.copy()
        t0, q0, _ = self._samples[index - 1]
        return q0 + (q1 - q0) * (t - t0) / (t1 - t0)
