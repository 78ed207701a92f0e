"""Where stereo pairs come from besides ROS topics: two USB cameras (V4L2 via OpenCV) or files."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ibvs_core.errors import IbvsInputError


class SourceError(IbvsInputError):
    """A camera does not open or stops delivering, or a file source is empty or malformed."""


@dataclass(frozen=True)
class UsbSettings:
    """Capture settings of a USB pair (Logitech C920/C922 class)."""

    left_device: str = "/dev/video0"
    right_device: str = "/dev/video2"
    side_by_side: bool = False
    width: int = 640
    height: int = 480
    fps: float = 30.0
    exposure: float = -1.0
    max_pair_skew: float = 0.010
    capture_latency: float = 0.0


def _device(spec: str) -> int | str:
    return int(spec) if spec.isdigit() else spec


def capture_time(driver_msec: float, monotonic_now: float, wall_now: float, capture_latency: float) -> float:
    """The wall-clock capture time of a frame just grabbed.

    V4L2 stamps each buffer on ``CLOCK_MONOTONIC`` when the driver fills it; OpenCV reports that as
    ``CAP_PROP_POS_MSEC``. Where it is given (> 0, and not after the grab) it is moved to the wall clock by
    the current wall - monotonic offset. Otherwise the time right after the grab, less the measured
    ``capture_latency`` (exposure end to grab return, s), stands in.
    """
    driver_s = driver_msec * 1e-3
    if 0.0 < driver_s <= monotonic_now:
        return wall_now - (monotonic_now - driver_s)
    return wall_now - capture_latency


class UsbStereoSource:
    """Two V4L2 cameras (or one side-by-side device); frames paired by capture time.

    ``grab()`` is called on both devices back to back before ``retrieve()`` so the exposures are as close
    as the drivers allow; a pair whose grab times differ by more than ``max_pair_skew`` is refused.
    """

    def __init__(self, settings: UsbSettings) -> None:
        self.settings = settings
        devices = [settings.left_device] if settings.side_by_side else [settings.left_device, settings.right_device]
        self._captures = []
        for device in devices:
            capture = cv2.VideoCapture(_device(device), cv2.CAP_V4L2)
            if not capture.isOpened():
                self.close()
                raise SourceError(f"camera {device} does not open")
            width = settings.width * (2 if settings.side_by_side else 1)
            capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            capture.set(cv2.CAP_PROP_FRAME_HEIGHT, settings.height)
            capture.set(cv2.CAP_PROP_FPS, settings.fps)
            if settings.exposure >= 0.0:
                capture.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)
                capture.set(cv2.CAP_PROP_EXPOSURE, settings.exposure)
            self._captures.append(capture)

    def read(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The next pair (BGR images) and its capture time (``time.time()`` seconds, one for both images: the
        mean of the two cameras' :func:`capture_time`)."""
        stamps = []
        for capture in self._captures:
            if not capture.grab():
                raise SourceError("camera stopped delivering frames (unplugged?)")
            stamps.append(capture_time(capture.get(cv2.CAP_PROP_POS_MSEC), time.monotonic(), time.time(),
                                       self.settings.capture_latency))
        if stamps[-1] - stamps[0] > self.settings.max_pair_skew:
            raise SourceError(f"left/right grab times differ by {1e3 * (stamps[-1] - stamps[0]):.1f} ms")
        frames = []
        for capture in self._captures:
            ok, frame = capture.retrieve()
            if not ok:
                raise SourceError("camera returned no image")
            frames.append(frame)
        if self.settings.side_by_side:
            half = frames[0].shape[1] // 2
            frames = [frames[0][:, :half], frames[0][:, half:]]
        return frames[0], frames[1], float(np.mean(stamps))

    def close(self) -> None:
        """Release the devices."""
        for capture in self._captures:
            capture.release()
        self._captures = []


class FileStereoSource:
    """Image pairs from a folder (``left*``/``right*`` files, sorted) or two video files, in a loop."""

    IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

    def __init__(self, path: str | Path, loop: bool = True) -> None:
        path = Path(path)
        self._loop = loop
        self._index = 0
        self._videos: list[cv2.VideoCapture] = []
        if path.is_dir():
            self._pairs = [(left, path / left.name.replace("left", "right", 1)) for left in sorted(path.glob("left*"))
                           if left.suffix.lower() in self.IMAGE_SUFFIXES]
            missing = [str(right) for _, right in self._pairs if not right.is_file()]
            if missing:
                raise SourceError(f"{path}: right images missing for {missing}")
            if not self._pairs:
                raise SourceError(f"{path}: no left*/right* image pairs")
        else:
            raise SourceError(f"{path}: not a folder of image pairs (for videos use from_videos)")

    @classmethod
    def from_videos(cls, left: str | Path, right: str | Path, loop: bool = True) -> FileStereoSource:
        """Two video files played in step."""
        source = cls.__new__(cls)
        source._loop, source._index, source._pairs = loop, 0, []
        source._videos = [cv2.VideoCapture(str(left)), cv2.VideoCapture(str(right))]
        for name, video in zip((left, right), source._videos):
            if not video.isOpened():
                raise SourceError(f"video {name} does not open")
        return source

    def read(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The next pair (BGR or greyscale as stored) and its capture time (``time.time()`` when it was read);
        raises :class:`SourceError` at the end without loop."""
        if self._videos:
            frames = [video.read() for video in self._videos]
            if not all(ok for ok, _ in frames):
                if not self._loop:
                    raise SourceError("end of videos")
                for video in self._videos:
                    video.set(cv2.CAP_PROP_POS_FRAMES, 0)
                frames = [video.read() for video in self._videos]
            return frames[0][1], frames[1][1], time.time()
        if self._index >= len(self._pairs):
            if not self._loop:
                raise SourceError("end of image pairs")
            self._index = 0
        left_path, right_path = self._pairs[self._index]
        self._index += 1
        left, right = cv2.imread(str(left_path), cv2.IMREAD_UNCHANGED), cv2.imread(str(right_path), cv2.IMREAD_UNCHANGED)
        if left is None or right is None:
            raise SourceError(f"cannot read {left_path} / {right_path}")
        return left, right, time.time()

    def close(self) -> None:
        """Release video files."""
        for video in self._videos:
            video.release()
