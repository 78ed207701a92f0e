"""Detection in a window around where the target was last seen, the whole image when it was not.

A 640x480 frame costs the ArUco detector ~1.3 ms and the round part's adaptive threshold ~4 ms; a window of
the target with a margin costs a fraction of that, with the same features (the detectors work on pixel
neighbourhoods much smaller than the window). The window is the last features' bounding box grown by
``max(margin_px, margin_fraction * its larger side)`` on every side (the larger term keeps the part's rim
and the marker's quiet zone inside, and covers the image motion between frames). When the window gives
no complete detection (the target moved out of it, a feature was lost), the same frame is searched whole;
optionally the whole frame is also searched every ``full_search_every`` frames (1: every frame, no windows).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from feature_tracker.preprocessing import DetectionImage, Window
from feature_tracker.targets import TargetConfigError


class Target(Protocol):
    """What a target model offers (see :mod:`feature_tracker.targets`)."""

    feature_names: tuple[str, ...]

    def detect(self, grey: np.ndarray, bgr: np.ndarray | None = None) -> np.ndarray: ...


@dataclass(frozen=True)
class RegionSettings:
    """How large the window is and how often the whole frame is searched anyway (0: only when lost)."""

    margin_px: float = 24.0
    margin_fraction: float = 0.5
    full_search_every: int = 0

    def __post_init__(self) -> None:
        if self.margin_px < 0.0 or self.margin_fraction < 0.0 or self.full_search_every < 0:
            raise TargetConfigError(f"region settings must be non-negative: {self}")


class RegionOfInterestDetector:
    """One image's detector (left and right each need their own): ``detect`` like the target's."""

    def __init__(self, target: Target, settings: RegionSettings | None = None) -> None:
        self.target = target
        self.settings = settings or RegionSettings()
        self._last: np.ndarray | None = None
        self._frames_since_full = 0
        self.last_search = "full"

    @property
    def feature_names(self) -> tuple[str, ...]:
        """The wrapped target's feature names."""
        return self.target.feature_names

    def reset(self) -> None:
        """Forget the last detection (the next frame is searched whole)."""
        self._last = None

    def window(self, shape: tuple[int, ...]) -> Window | None:
        """``(u0, v0, u1, v1)`` of the next search, ``None`` for the whole image."""
        s = self.settings
        due = s.full_search_every and self._frames_since_full + 1 >= s.full_search_every
        if self._last is None or due:
            return None
        low, high = self._last.min(axis=0), self._last.max(axis=0)
        margin = max(s.margin_px, s.margin_fraction * float(np.max(high - low)))
        height, width = shape[:2]
        u0, v0 = (max(int(np.floor(c - margin)), 0) for c in low)
        u1, v1 = min(int(np.ceil(high[0] + margin)) + 1, width), min(int(np.ceil(high[1] + margin)) + 1, height)
        if (u0, v0, u1, v1) == (0, 0, width, height):
            return None
        return u0, v0, u1, v1

    def detect(self, image: DetectionImage) -> np.ndarray:
        """The target's pixels (NaN rows for features not seen), from the window when it holds them all."""
        window = self.window(image.shape)
        if window is not None:
            pixels = self.target.detect(image.grey(window), image.bgr(window))
            if np.isfinite(pixels).all():
                self._frames_since_full += 1
                self._last = pixels + np.array(window[:2], dtype=float)
                self.last_search = "window"
                return self._last.copy()
        pixels = self.target.detect(image.grey(), image.bgr())
        self._frames_since_full = 0
        self._last = pixels.copy() if np.isfinite(pixels).all() else None
        self.last_search = "full"
        return pixels
