"""Real photographs (scikit-image's bundled data) framed as naoqi_driver2's camera would deliver them."""

from __future__ import annotations

import cv2
import numpy as np


def qvga(image: np.ndarray) -> np.ndarray:
    """A photo (grey or RGB) letterboxed into 320x240, the size naoqi_driver2 publishes."""
    height, width = image.shape[:2]
    scale = min(320 / width, 240 / height)
    size = (round(width * scale), round(height * scale))
    frame = np.zeros((240, 320, *image.shape[2:]), np.uint8)
    x, y = (320 - size[0]) // 2, (240 - size[1]) // 2
    frame[y:y + size[1], x:x + size[0]] = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return frame
