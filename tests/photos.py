"""Real photographs (scikit-image's bundled data) framed as naoqi_driver2's camera would deliver them."""

from __future__ import annotations

import cv2
import numpy as np


def qvga(image: np.ndarray) -> np.ndarray:
    """A photo (grey or RGB) letterboxed into 320x240, the size naoqi_driver2 publishes."""
    return letterbox(image, 320, 240)


def letterbox(image: np.ndarray, frame_width: int, frame_height: int) -> np.ndarray:
    """A photo (grey or RGB) scaled to fit a black frame_width x frame_height frame, centred."""
    height, width = image.shape[:2]
    scale = min(frame_width / width, frame_height / height)
    size = (round(width * scale), round(height * scale))
    frame = np.zeros((frame_height, frame_width, *image.shape[2:]), np.uint8)
    x, y = (frame_width - size[0]) // 2, (frame_height - size[1]) // 2
    frame[y:y + size[1], x:x + size[0]] = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return frame
