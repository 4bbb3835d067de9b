"""sensor_msgs/Image -> grey numpy frame, validated, for perception, the agent and offline training.

Works on any object with the Image fields (rclpy messages and rosbags-decoded ones alike).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from socialdqn_common.camera import ENCODING_CHANNELS as CHANNELS


class ImageError(ValueError):
    """An image the stack cannot use, with the reason."""


def image_to_gray(image: Any, expect_size: tuple[int, int] | None = None) -> np.ndarray:
    """(height, width) uint8 grey; ``expect_size`` is (width, height), checked when given."""
    encoding = str(image.encoding).lower()
    if encoding not in CHANNELS:
        raise ImageError(f"unsupported encoding {image.encoding!r}; expected one of {', '.join(CHANNELS)}")
    width, height, step = int(image.width), int(image.height), int(image.step)
    if width <= 0 or height <= 0:
        raise ImageError(f"empty image {width}x{height}")
    if expect_size is not None and (width, height) != tuple(expect_size):
        raise ImageError(f"image is {width}x{height}, expected {expect_size[0]}x{expect_size[1]}")
    channels = CHANNELS[encoding]
    data = np.frombuffer(bytes(image.data) if not isinstance(image.data, np.ndarray) else image.data, np.uint8)
    if step < width * channels or data.size != step * height:
        raise ImageError(f"{encoding} {width}x{height}: step {step} and {data.size} bytes do not fit")
    pixels = data.reshape(height, step)[:, : width * channels].reshape(height, width, channels)
    if channels == 1:
        return np.ascontiguousarray(pixels[:, :, 0])
    code = cv2.COLOR_RGB2GRAY if encoding == "rgb8" else cv2.COLOR_BGR2GRAY
    return cv2.cvtColor(np.ascontiguousarray(pixels), code)
