"""sensor_msgs/Image <-> numpy, for the encodings the product uses (the project's own small cv_bridge; the
encodings' greyscale and BGR forms are :mod:`ibvs_core.image_encoding`)."""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from ibvs_core.image_encoding import ImageConversionError

ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "mono8": (np.uint8, 1), "mono16": (np.uint16, 1)}


def to_image_msg(array: np.ndarray, encoding: str, header: Header | None = None) -> Image:
    """An Image message holding ``array`` (HxW or HxWxC) in ``encoding``."""
    if encoding not in ENCODINGS:
        raise ImageConversionError(f"unsupported encoding {encoding!r}; supported: {sorted(ENCODINGS)}")
    dtype, channels = ENCODINGS[encoding]
    array = np.ascontiguousarray(array, dtype=dtype)
    if array.ndim != (2 if channels == 1 else 3) or (channels > 1 and array.shape[2] != channels):
        raise ImageConversionError(f"array of shape {array.shape} does not fit encoding {encoding}")
    msg = Image(height=array.shape[0], width=array.shape[1], encoding=encoding,
                is_bigendian=0, step=array.shape[1] * channels * array.itemsize)
    if header is not None:
        msg.header = header
    msg.data = array.tobytes()
    return msg


def from_image_msg(msg: Image) -> np.ndarray:
    """The pixels of an Image message as an HxW or HxWxC array: read-only, and a view of the message's data
    (no copy) when its rows are packed and its byte order is the machine's."""
    if msg.encoding not in ENCODINGS:
        raise ImageConversionError(f"unsupported encoding {msg.encoding!r}; supported: {sorted(ENCODINGS)}")
    dtype, channels = ENCODINGS[msg.encoding]
    row_bytes = msg.width * channels * np.dtype(dtype).itemsize
    if msg.width == 0 or msg.height == 0 or msg.step < row_bytes or len(msg.data) < msg.step * msg.height:
        raise ImageConversionError(f"image {msg.width}x{msg.height} step {msg.step} with {len(msg.data)} bytes "
                                   f"is inconsistent for {msg.encoding}")
    rows = np.frombuffer(msg.data, dtype=np.uint8, count=msg.step * msg.height).reshape(msg.height, msg.step)
    packed = rows[:, :row_bytes] if msg.step == row_bytes else rows[:, :row_bytes].copy()
    pixels = packed.view(np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<"))
    shape = (msg.height, msg.width) if channels == 1 else (msg.height, msg.width, channels)
    image = pixels.reshape(shape).astype(dtype, copy=False)
    image.flags.writeable = False
    return image
