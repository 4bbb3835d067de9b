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


def to_network_frame(frame: np.ndarray, size: int = FRAME_SIZE) -> np.ndarray:
    """Resize a camera frame to the Q-network's input: bilinear, aspect ratio ignored (as SocialDQN).

    A larger frame (the robot's 640x480 mode) is first averaged down to the simulator's 320x240, so
    the network sees what it saw in training rather than a bilinear 640 -> 198 resize, which aliases.
    """
    if frame.shape[0] > TRAINING_FRAME[0] and frame.shape[1] > TRAINING_FRAME[1]:
        frame = cv2.resize(frame, TRAINING_FRAME[::-1], interpolation=cv2.INTER_AREA)
    return cv2.resize(frame, (size, size), interpolation=cv2.INTER_LINEAR)
