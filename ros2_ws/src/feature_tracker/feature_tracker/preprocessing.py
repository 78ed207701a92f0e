"""What the detectors are given: an image's greyscale (and BGR for colour targets), converted over the region
searched only, with the paper's optional preprocessing (2D discrete wavelet denoising, edge/corner sharpening)."""
from __future__ import annotations

import cv2
import numpy as np
import pywt

from ibvs_core.image_encoding import check_grey_convertible, to_bgr, to_grey

Window = tuple[int, int, int, int]
"""``(u0, v0, u1, v1)``: columns u0..u1-1 and rows v0..v1-1 of an image."""


def crop(image: np.ndarray, window: Window | None) -> np.ndarray:
    """The view of ``image`` inside ``window`` (``None``: the whole image)."""
    if window is None:
        return image
    u0, v0, u1, v1 = window
    return image[v0:v1, u0:u1]


def wavelet_denoise(grey: np.ndarray, wavelet: str = "db2", levels: int = 2) -> np.ndarray:
    """Soft-threshold the detail coefficients of a 2D DWT (universal threshold, noise from the finest
    diagonal band's median absolute deviation) and reconstruct; same shape and dtype as the input."""
    data = grey.astype(np.float32)
    coefficients = pywt.wavedec2(data, wavelet, level=levels)
    sigma = np.median(np.abs(coefficients[-1][2])) / 0.6745
    threshold = sigma * np.sqrt(2.0 * np.log(data.size))
    denoised = [coefficients[0]] + [tuple(pywt.threshold(band, threshold, mode="soft") for band in level)
                                    for level in coefficients[1:]]
    restored = pywt.waverec2(denoised, wavelet)[:grey.shape[0], :grey.shape[1]]
    return np.clip(restored, 0, 255).astype(grey.dtype)


def sharpen(grey: np.ndarray, amount: float = 1.0, sigma: float = 1.0) -> np.ndarray:
    """Unsharp masking: ``grey + amount * (grey - blur(grey))``."""
    blurred = cv2.GaussianBlur(grey, (0, 0), sigma)
    return cv2.addWeighted(grey, 1.0 + amount, blurred, -amount, 0)


def preprocess(grey: np.ndarray, denoise: bool, sharpen_amount: float) -> np.ndarray:
    """The configured chain: optional wavelet denoising, then optional sharpening."""
    if denoise:
        grey = wavelet_denoise(grey)
    if sharpen_amount > 0.0:
        grey = sharpen(grey, sharpen_amount)
    return grey


class DetectionImage:
    """One camera image as a detector takes it: the greyscale (preprocessed) and, for a colour target
    (``colour``), the BGR image, of the whole image or of a window, made when asked for.

    Without preprocessing a window's greyscale is converted from the window alone: converting a whole
    640x480 rgb8 image was 0.14-0.33 ms, a search window's 0.03 ms. With preprocessing the whole image is
    converted and preprocessed once and windows are cut from it (the wavelet threshold is the whole image's).
    """

    def __init__(self, image: np.ndarray, encoding: str = "mono8", denoise: bool = False,
                 sharpen_amount: float = 0.0, colour: bool = False) -> None:
        check_grey_convertible(encoding)
        self.image, self.encoding, self.colour = image, encoding, colour
        self.denoise, self.sharpen_amount = denoise, sharpen_amount
        self._whole_grey: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``."""
        return self.image.shape[:2]

    @property
    def preprocessed(self) -> bool:
        """Whether the greyscale is denoised or sharpened."""
        return self.denoise or self.sharpen_amount > 0.0

    def grey(self, window: Window | None = None) -> np.ndarray:
        """The greyscale of ``window`` (``None``: the whole image)."""
        if not self.preprocessed:
            return to_grey(crop(self.image, window), self.encoding)
        if self._whole_grey is None:
            self._whole_grey = preprocess(to_grey(self.image, self.encoding), self.denoise, self.sharpen_amount)
        return crop(self._whole_grey, window)

    def bgr(self, window: Window | None = None) -> np.ndarray | None:
        """The BGR image of ``window`` (``None``: the whole image) for a colour target, else ``None``."""
        return to_bgr(crop(self.image, window), self.encoding) if self.colour else None
