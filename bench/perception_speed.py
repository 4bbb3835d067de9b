"""Robot perception speed: per-frame processing time of hri_perception's haar_fer pipeline at 320x240.

Pepper's camera sends 10 fps, so a frame must be processed in well under 100 ms on the one core
the laptop leaves to perception. Two frames: the astronaut photo (one face: Haar, eyes, fer) and a
simulator frame (no face: the Haar search alone).
"""

from __future__ import annotations

import argparse
import math
import time

import cv2
import numpy as np
import torch
from _common import machine, median_time
from hri_perception.detector import HaarFerDetector
from hri_perception.faces import FaceDetector, crop
from hri_perception.fer_model import ExpressionClassifier
from sim_human.camera import Camera
from sim_human.config import SimConfig
from sim_human.styles import Scene
from skimage import data


def astronaut_frame() -> np.ndarray:
    """The astronaut scaled to 240x240 and centred in a 320x240 grey frame."""
    frame = np.zeros((240, 320), np.uint8)
    frame[:, 40:280] = cv2.resize(cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY), (240, 240),
                                  interpolation=cv2.INTER_AREA)
    return frame


def sim_frame() -> np.ndarray:
    """The simulated person 2 m ahead, facing the robot (no real face for Haar to find)."""
    return Camera(SimConfig()).render(Scene(0.0, (0.0, 0.0), 0.0, (2.0, 0.0), math.pi, math.pi, "neutral"))


def measure(pipeline: HaarFerDetector, frame: np.ndarray, frames: int) -> tuple[np.ndarray, object]:
    for i in range(5):  # warm-up
        pipeline.process(frame, i)
    times = np.empty(frames)
    for i in range(frames):
        start = time.perf_counter()
        signals = pipeline.process(frame, i)
        times[i] = (time.perf_counter() - start) * 1e3
    return times, signals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    faces = FaceDetector()
    pipeline = HaarFerDetector(faces, ExpressionClassifier(num_threads=1))
    print(f"machine: {machine()}")
    print(f"haar_fer at 320x240, one thread (scale_factor {faces.scale_factor}, min_neighbors "
          f"{faces.min_neighbors}, min_size {faces.min_size}), {args.frames} frames each:")
    for name, frame in (("with a face (astronaut)", astronaut_frame()), ("without a face (sim frame)", sim_frame())):
        times, signals = measure(pipeline, frame, args.frames)
        p50, p95, worst = np.percentile(times, 50), np.percentile(times, 95), times.max()
        seen = f"{signals.expression} {signals.confidence:.2f}, gazing {signals.gazing}" if signals.face_id \
            else "no face"
        print(f"  {name:28s} p50 {p50:5.1f} ms  p95 {p95:5.1f} ms  max {worst:5.1f} ms  "
              f"-> max {1e3 / p95:4.0f} fps at p95 ({seen})")
    frame = astronaut_frame()
    box = faces.detect(frame)[0]
    face = crop(frame, box)
    stages = {"Haar faces": lambda: faces.detect(frame), "eyes (gaze proxy)": lambda: faces.looks_at_camera(frame, box),
              "fer TFLite": lambda: pipeline.classifier.classify(face)}
    print("  stages with a face (median): " + ", ".join(
        f"{name} {median_time(fn, 100) * 1e3:.2f} ms" for name, fn in stages.items()))
    print("Pepper's camera: 10 fps = 100 ms per frame")


if __name__ == "__main__":
    main()
