"""Image <-> numpy round trips and refusal of inconsistent messages."""
import numpy as np
import pytest

from ibvs_common.image_conversion import from_image_msg, to_image_msg
from ibvs_core.image_encoding import ImageConversionError


@pytest.mark.parametrize("encoding, shape, dtype", [("rgb8", (4, 5, 3), np.uint8), ("mono8", (4, 5), np.uint8),
                                                    ("mono16", (3, 2), np.uint16)])
def test_round_trip(encoding, shape, dtype):
    array = np.arange(np.prod(shape), dtype=dtype).reshape(shape)
    msg = to_image_msg(array, encoding)
    assert msg.step == shape[1] * (3 if encoding == "rgb8" else 1) * np.dtype(dtype).itemsize
    np.testing.assert_array_equal(from_image_msg(msg), array)


def test_padded_rows_are_read():
    msg = to_image_msg(np.zeros((2, 3), np.uint8), "mono8")
    msg.step = 4
    msg.data = bytes([1, 2, 3, 99, 4, 5, 6, 99])
    np.testing.assert_array_equal(from_image_msg(msg), [[1, 2, 3], [4, 5, 6]])


def test_inconsistent_messages_raise():
    msg = to_image_msg(np.zeros((4, 4, 3), np.uint8), "rgb8")
    msg.data = bytes(10)
    with pytest.raises(ImageConversionError):
        from_image_msg(msg)
    msg.encoding = "yuv422"
    with pytest.raises(ImageConversionError):
        from_image_msg(msg)
    with pytest.raises(ImageConversionError):
        to_image_msg(np.zeros((4, 4)), "rgb8")


def test_packed_images_are_read_without_a_copy_and_read_only():
    msg = to_image_msg(np.arange(60, dtype=np.uint8).reshape(4, 5, 3), "rgb8")
    image = from_image_msg(msg)
    assert not image.flags.writeable
    assert np.shares_memory(image, np.frombuffer(msg.data, dtype=np.uint8))
