"""Robot perception speed: per-frame processing time of hri_perception's haar_fer pipeline, 640x480 and 320x240.

Pepper's camera sends 10 fps, so a frame must be processed in well under 100 ms on the core(s) the
laptop leaves to perception. The detector runs with the robot's parameters
(``hri_perception_robot.yaml``: 640x480, the cascade's smallest window) and, for comparison, the
same at 320x240. Three frames per resolution: the astronaut photo (one large face: Haar, eyes,
fer), her head 2.5 m away on a textured photo (bench/face_recall.py's scenes: the small-face case
the VGA mode is for) and a simulator frame (no face: the Haar search alone).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from _common import machine, median_time
from face_recall import backgrounds, compose, heads, robot_detector, to_qvga
from hri_perception.detector import HaarFerDetector
from hri_perception.faces import FaceDetector, crop
from hri_perception.fer_model import ExpressionClassifier
from sim_human.camera import HEAD_RADIUS_M, Camera
from sim_human.config import SimConfig
from sim_human.styles import Scene
from skimage import data


def astronaut_frame() -> np.ndarray:
    """The astronaut scaled to 480x480 and centred in a 640x480 grey frame."""
    frame = np.zeros((480, 640), np.uint8)
    frame[:, 80:560] = cv2.resize(cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY), (480, 480),
                                  interpolation=cv2.INTER_AREA)
    return frame


def distant_face_frame(distance_m: float = 2.5) -> np.ndarray:
    """Her head as high as the simulator's head at ``distance_m``, on the coffee photo."""
    height_qvga = 2 * HEAD_RADIUS_M * Camera(SimConfig()).focal / distance_m
    frame, _ = compose(backgrounds()["coffee"], heads()[0][0], height_qvga, 0.0, (320.0, 180.0))
    return frame


def sim_frame() -> np.ndarray:
    """The simulated person 2 m ahead, facing the robot (no real face for Haar to find), at 640x480."""
    frame = Camera(SimConfig()).render(Scene(0.0, (0.0, 0.0), 0.0, (2.0, 0.0), math.pi, math.pi, "neutral"))
    return cv2.resize(frame, (640, 480), interpolation=cv2.INTER_LINEAR)


def measure(pipeline: HaarFerDetector, frame: np.ndarray, frames: int) -> tuple[np.ndarray, object]:
    for i in range(5):  # warm-up
        pipeline.process(frame, i)
    times = np.empty(frames)
    for i in range(frames):
        start = time.perf_counter()
        signals = pipeline.process(frame, i)
        times[i] = (time.perf_counter() - start) * 1e3
    return times, signals


def report(pipeline: HaarFerDetector, frames: dict[str, np.ndarray], count: int) -> None:
    for name, frame in frames.items():
        times, signals = measure(pipeline, frame, count)
        p50, p95, worst = np.percentile(times, 50), np.percentile(times, 95), times.max()
        seen = f"{signals.expression} {signals.confidence:.2f}, gazing {signals.gazing}" if signals.face_id \
            else "no face"
        print(f"    {name:30s} p50 {p50:5.1f} ms  p95 {p95:5.1f} ms  max {worst:5.1f} ms  "
              f"-> max {1e3 / p95:4.0f} fps at p95 ({seen})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="OpenCV threads (cv_threads)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    faces = robot_detector()
    pipeline = HaarFerDetector(faces, ExpressionClassifier(num_threads=1))
    load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    print(f"machine: {machine()}; load average {load} (other work on the cores slows every figure)")
    print(f"haar_fer with the robot's detector (scale_factor {faces.scale_factor}, min_neighbors "
          f"{faces.min_neighbors}, min_size {faces.min_size}), {args.frames} frames each:")
    vga = {"with a face (astronaut)": astronaut_frame(), "a head 2.5 m away (coffee photo)": distant_face_frame(),
           "without a face (sim frame)": sim_frame()}
    for threads in args.threads:
        cv2.setNumThreads(threads)
        for resolution, frames in (("640x480", vga), ("320x240", {k: to_qvga(v) for k, v in vga.items()})):
            print(f"  {resolution}, {threads} OpenCV thread(s):")
            report(pipeline, frames, args.frames)
    cv2.setNumThreads(1)
    frame = vga["with a face (astronaut)"]
    box = faces.detect(frame)[0]
    face = crop(frame, box)
    old = FaceDetector()  # the code's defaults: min_neighbors 5, min_size 30
    stages = {"Haar faces": lambda: faces.detect(frame), "Haar, code defaults": lambda: old.detect(frame),
              "eyes (gaze proxy)": lambda: faces.looks_at_camera(frame, box),
              "fer TFLite": lambda: pipeline.classifier.classify(face)}
    print("  stages at 640x480 with a face, one thread (median): " + ", ".join(
        f"{name} {median_time(fn, 20) * 1e3:.1f} ms" for name, fn in stages.items()))
    print("Pepper's camera: 10 fps = 100 ms per frame")


if __name__ == "__main__":
    main()
