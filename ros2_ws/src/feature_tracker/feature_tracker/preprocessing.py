"""Image preprocessing from the paper: 2D discrete wavelet denoising and edge/corner sharpening."""
from __future__ import annotations

import cv2
import numpy as np
import pywt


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
