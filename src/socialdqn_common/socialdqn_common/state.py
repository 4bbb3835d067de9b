"""The DQN state: 8 grey camera frames 1 s apart, each resized to 198 x 198, and their majority
emotion. The simulator renders it, the agent node builds it from the camera, the offline loader
and the referee export rebuild it from bags; checkpoints record the frames and size they expect."""

from __future__ import annotations

import cv2
import numpy as np

FRAMES = 8
FRAME_SIZE = 198
FRAME_INTERVAL_S = 1.0  # SimDRLSR's timeBetweenCaptures: simulated (ROS) seconds between the frames
MAX_STEPS = 25  # SocialDQN's t_steps: an episode is truncated (not terminated) after this many steps
TRAINING_FRAME = (240, 320)  # (height, width): what the simulator renders and the network learned from
# What :func:`to_network_frame` computes from a grey camera frame, by name: checkpoints record it, and one
# recorded with another name is refused rather than fed frames it never saw. Another preprocessing (a
# silhouette, keypoints) would get another name.
PREPROCESSING = f"grey-area-{TRAINING_FRAME[1]}x{TRAINING_FRAME[0]}-bilinear-{FRAME_SIZE}"


def frame_spacing_s(stamps_ns: tuple[int, ...] | list[int]) -> float:
    """The spacing of a state's frames, in seconds: the median step between their stamps (a camera's
    frames fall on its own period, so single steps jitter by one)."""
    return float(np.median(np.diff(np.asarray(stamps_ns, np.int64)))) / 1e9


def same_spacing(a_s: float, b_s: float) -> bool:
    """Whether two frame spacings are one (within a quarter: a 10 Hz camera gives a 1 s state's frames
    0.9 to 1.1 s apart); the network learns the motion in 8 frames, so another spacing is other data."""
    return 0.8 <= a_s / b_s <= 1.25


def to_network_frame(frame: np.ndarray, size: int = FRAME_SIZE, out: np.ndarray | None = None) -> np.ndarray:
    """Resize a camera frame to the Q-network's input: bilinear, aspect ratio ignored (as SocialDQN).

    A larger frame (the robot's 640x480 mode) is first averaged down to the simulator's 320x240, so
    the network sees what it saw in training rather than a bilinear 640 -> 198 resize, which aliases.
    ``out``, a C-contiguous (size, size) uint8 array such as one frame of a state, receives the result
    without a copy (the simulator writes 8 per step).
    """
    if frame.shape[0] > TRAINING_FRAME[0] and frame.shape[1] > TRAINING_FRAME[1]:
        frame = cv2.resize(frame, TRAINING_FRAME[::-1], interpolation=cv2.INTER_AREA)
    if out is None:
        return cv2.resize(frame, (size, size), interpolation=cv2.INTER_LINEAR)
    if out.shape != (size, size) or out.dtype != np.uint8 or not out.flags.c_contiguous:  # else OpenCV reallocates
        raise ValueError(f"out must be a C-contiguous ({size}, {size}) uint8 array, not {out.dtype} {out.shape}")
    return cv2.resize(frame, (size, size), dst=out, interpolation=cv2.INTER_LINEAR)  # in place: out is valid
