"""The 8-bit image encodings' greyscale and BGR forms, as the detectors and the rectification take them."""
from __future__ import annotations

import cv2
import numpy as np

from ibvs_core.errors import IbvsInputError

GREY_CONVERSIONS = {"mono8": None, "rgb8": cv2.COLOR_RGB2GRAY, "bgr8": cv2.COLOR_BGR2GRAY}
"""OpenCV's colour conversion to greyscale of each 8-bit encoding (``None``: already grey)."""
BGR_CONVERSIONS = {"mono8": cv2.COLOR_GRAY2BGR, "rgb8": cv2.COLOR_RGB2BGR, "bgr8": None}
"""OpenCV's colour conversion to BGR of each 8-bit encoding (``None``: already BGR)."""


class ImageConversionError(IbvsInputError):
    """An image cannot be read or converted (unknown encoding, size or step inconsistent with its data)."""


def check_grey_convertible(encoding: str) -> None:
    """Raise :class:`ImageConversionError` unless :func:`to_grey` takes images of ``encoding``."""
    if encoding not in GREY_CONVERSIONS:
        raise ImageConversionError(f"no greyscale of {encoding!r} images; one of {sorted(GREY_CONVERSIONS)}")


def to_grey(image: np.ndarray, encoding: str) -> np.ndarray:
    """The greyscale of an 8-bit image of ``encoding`` (mono8 as it is)."""
    check_grey_convertible(encoding)
    code = GREY_CONVERSIONS[encoding]
    return image if code is None else cv2.cvtColor(image, code)


def to_bgr(image: np.ndarray, encoding: str) -> np.ndarray:
    """The BGR view of an 8-bit image of ``encoding`` (bgr8 as it is)."""
    if encoding not in BGR_CONVERSIONS:
        raise ImageConversionError(f"no BGR view of {encoding!r} images; one of {sorted(BGR_CONVERSIONS)}")
    code = BGR_CONVERSIONS[encoding]
    return image if code is None else cv2.cvtColor(image, code)
