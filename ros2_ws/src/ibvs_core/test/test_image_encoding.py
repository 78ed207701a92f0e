import numpy as np
import pytest

from ibvs_core.image_encoding import ImageConversionError, check_grey_convertible, to_bgr, to_grey


def test_greyscale_of_each_colour_order():
    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[..., 0] = 255
    assert to_grey(rgb, "rgb8")[0, 0] == 76 and to_grey(rgb, "bgr8")[0, 0] == 29, "red weighs 0.299, blue 0.114"
    mono = np.full((2, 2), 7, np.uint8)
    assert to_grey(mono, "mono8") is mono
    with pytest.raises(ImageConversionError):
        to_grey(mono.astype(np.uint16), "mono16")


def test_bgr_view_of_each_encoding():
    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[..., 0] = 255
    assert to_bgr(rgb, "rgb8")[0, 0].tolist() == [0, 0, 255] and to_bgr(rgb, "bgr8") is rgb
    assert to_bgr(np.full((2, 2), 9, np.uint8), "mono8")[0, 0].tolist() == [9, 9, 9]
    with pytest.raises(ImageConversionError):
        to_bgr(np.zeros((2, 2), np.uint16), "mono16")


def test_only_the_greyscale_encodings_are_accepted():
    for encoding in ("mono8", "rgb8", "bgr8"):
        check_grey_convertible(encoding)
    with pytest.raises(ImageConversionError, match="yuv422"):
        check_grey_convertible("yuv422")
