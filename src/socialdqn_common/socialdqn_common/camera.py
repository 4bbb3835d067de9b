"""The camera topic's image conventions, shared by every publisher of it (simulator, desk camera,
ALVideoDevice) and by its readers: frame id, the top camera's modes, encodings, the Image fields of a
pixel array, and the count of frames a reader expected but never got."""

from __future__ import annotations

from collections import deque
from typing import Any

FRAME_ID = "CameraTop_optical_frame"  # naoqi_driver2's frame for Pepper's top camera
# Pepper's top-camera modes the project uses, as ALVideoDevice numbers them (kQVGA, kVGA): id, width, height
NAOQI_RESOLUTIONS = {"qvga": (1, 320, 240), "vga": (2, 640, 480)}


def size_name(width: int, height: int) -> str:
    """An image size as bags and configs name it: "WIDTHxHEIGHT"."""
    return f"{width}x{height}"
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


class DroppedFrames:
    """Camera frames a consumer expected but never got, judged from the gaps in their header stamps.

    The camera's period is the lower quartile of the last ``window`` stamp steps (frames that did
    arrive back to back, as long as fewer than three in four steps lost one); a step of k periods
    means k - 1 frames were lost on the way (a full DDS queue, a best-effort drop, a callback that
    fell behind), which nothing else would show. A step rounds to a whole number of periods, so stamp
    jitter below half a period is not counted, and one late frame (a short step, then a long one) is
    not taken for the period, as the smallest step was. A stamp that goes backwards (a restarted
    simulator) starts the period afresh; repeated stamps are ignored.
    """

    def __init__(self, window: int = 50) -> None:
        self.steps: deque[int] = deque(maxlen=window)
        self.last_ns: int | None = None
        self.period_ns = 0  # the period the last drops were judged by (kept when a restart clears the steps)
        self.frames = 0
        self.dropped = 0
        self.reported = 0

    def add(self, stamp_ns: int) -> None:
        self.frames += 1
        if self.last_ns is not None:
            step = stamp_ns - self.last_ns
            if step == 0:
                return
            if step < 0:
                self.steps.clear()
            else:
                self.steps.append(step)
                self.period_ns = sorted(self.steps)[len(self.steps) // 4]
                self.dropped += max(0, round(step / self.period_ns) - 1)
        self.last_ns = stamp_ns

    def report(self) -> str | None:
        """A log line about the frames dropped since the last report, or None when there were none."""
        new, self.reported = self.dropped - self.reported, self.dropped
        if new == 0:
            return None
        period_ms = self.period_ns / 1e6
        return (f"{new} camera frames dropped since the last report ({self.dropped} of "
                f"{self.frames + self.dropped} since start), judged from gaps in the image stamps "
                f"(one frame every {period_ms:.0f} ms)")
