"""The camera topic's image conventions, shared by every publisher of it (simulator, desk camera,
ALVideoDevice) and by its readers: frame id, encodings, and the Image fields of a pixel array."""

from __future__ import annotations

from typing import Any

FRAME_ID = "CameraTop_optical_frame"  # naoqi_driver2's frame for Pepper's top camera
ENCODING_CHANNELS = {"mono8": 1, "rgb8": 3, "bgr8": 3}


def image_fields(pixels: Any, encoding: str) -> dict[str, Any]:
    """``sensor_msgs/Image`` fields of a contiguous uint8 array, (H, W) for mono8 or (H, W, 3)."""
    if encoding not in ENCODING_CHANNELS:
        raise ValueError(f"encoding must be one of {tuple(ENCODING_CHANNELS)}, not {encoding!r}")
    height, width = pixels.shape[:2]
    channels = pixels.shape[2] if len(pixels.shape) == 3 else 1
    if channels != ENCODING_CHANNELS[encoding]:
        raise ValueError(f"{encoding} needs {ENCODING_CHANNELS[encoding]} channel(s), the array has {channels}")
    return {"height": height, "width": width, "encoding": encoding, "is_bigendian": 0, "step": width * channels,
            "data": pixels.tobytes()}
