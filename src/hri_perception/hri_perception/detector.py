"""The robot's perception pipeline: one grey camera frame -> FrameSignals, from the image alone.

Haar face -> tracked id -> expression (fer on the crop, or NAOqi's own estimate) and gaze (the
frontal proxy, or NAOqi's ALGazeAnalysis). Each frame's processing time is kept, because the
pipeline must keep up with the camera (10 fps on Pepper) for the agent's frame stamps to be filled.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from socialdqn_common.records import FrameSignals, NaoqiExpression

from hri_perception.faces import FaceDetector, crop
from hri_perception.fer_model import ExpressionClassifier, naoqi_expression
from hri_perception.relay import DISENGAGED, ENGAGED
from hri_perception.tracker import FaceTracker

EXPRESSION_SOURCES = ("fer", "naoqi")
GAZE_SOURCES = ("frontal", "naoqi")


@dataclass(frozen=True)
class TimingSummary:
    count: int  # frames processed since start
    mean_ms: float  # over the frames summarised
    p95_ms: float
    max_ms: float


class ProcessingStats:
    """Per-frame processing times: a total count and a rolling window for mean/p95."""

    def __init__(self, window: int = 300) -> None:
        self.times_ms: deque[float] = deque(maxlen=window)
        self.count = 0

    def add(self, ms: float) -> None:
        self.times_ms.append(ms)
        self.count += 1

    def summary(self, last: int | None = None) -> TimingSummary:
        """Over the window, or over its ``last`` frames (a report period's)."""
        times = np.fromiter(self.times_ms, float)
        if last is not None:
            times = times[len(times) - min(last, len(times)):]
        if not times.size:
            return TimingSummary(self.count, 0.0, 0.0, 0.0)
        return TimingSummary(self.count, float(times.mean()), float(np.percentile(times, 95)), float(times.max()))


class HaarFerDetector:
    """Stateful (tracker, latest NAOqi inputs): feed frames in order. ``clock`` is monotonic seconds; the
    NAOqi inputs age by arrival time, since ``LOOKING_AT_ROBOT`` carries no stamp of its own."""

    def __init__(self, faces: FaceDetector, classifier: ExpressionClassifier, tracker: FaceTracker | None = None,
                 expression_source: str = "fer", gaze_source: str = "frontal", naoqi_max_age_s: float = 1.0,
                 crop_margin: float = 0.1, clock: Callable[[], float] = time.monotonic) -> None:
        if expression_source not in EXPRESSION_SOURCES:
            raise ValueError(f"expression_source must be one of {EXPRESSION_SOURCES}, not {expression_source!r}")
        if gaze_source not in GAZE_SOURCES:
            raise ValueError(f"gaze_source must be one of {GAZE_SOURCES}, not {gaze_source!r}")
        if naoqi_max_age_s <= 0:
            raise ValueError(f"naoqi_max_age_s must be > 0, not {naoqi_max_age_s}")
        self.faces = faces
        self.classifier = classifier
        self.tracker = tracker or FaceTracker()
        self.expression_source = expression_source
        self.gaze_source = gaze_source
        self.max_age_s = naoqi_max_age_s
        self.crop_margin = crop_margin
        self.clock = clock
        self.stats = ProcessingStats()
        self.naoqi: tuple[float, str, float] | None = None  # (arrival, expression, confidence)
        self.looking: tuple[float, bool] | None = None  # (arrival, looking at the robot)
        self.expression_fallbacks = 0  # faces classified by fer because the NAOqi estimate was missing or old
        self.gaze_stale = 0  # faces counted as not gazing because the NAOqi gaze was missing or old

    def set_naoqi_expression(self, record: NaoqiExpression) -> None:
        expression, confidence = naoqi_expression(record.properties)
        self.naoqi = (self.clock(), expression, confidence)

    def set_looking_at_robot(self, looking: bool) -> None:
        self.looking = (self.clock(), bool(looking))

    def process(self, gray: np.ndarray, stamp_ns: int) -> FrameSignals:
        start = time.perf_counter()
        try:
            return self._signals(gray, stamp_ns)
        finally:
            self.stats.add((time.perf_counter() - start) * 1e3)

    def _signals(self, gray: np.ndarray, stamp_ns: int) -> FrameSignals:
        height, width = gray.shape[:2]
        found = self.faces.detect_supported(gray)
        box, face_id = self.tracker.update([box for box, _ in found], [support for _, support in found])
        if box is None:
            return FrameSignals(stamp_ns=stamp_ns, image_width=width, image_height=height)
        expression, confidence = self._expression(gray, box)
        gazing = self._gazing(gray, box)
        return FrameSignals(stamp_ns=stamp_ns, face_id=face_id, expression=expression, gazing=gazing,
                            engagement=ENGAGED if gazing else DISENGAGED, roi=list(box), confidence=confidence,
                            image_width=width, image_height=height)

    def _fresh(self, arrival: float) -> bool:
        return self.clock() - arrival <= self.max_age_s

    def _expression(self, gray: np.ndarray, box) -> tuple[str, float]:
        if self.expression_source == "naoqi":
            if self.naoqi is not None and self._fresh(self.naoqi[0]):
                return self.naoqi[1], self.naoqi[2]
            self.expression_fallbacks += 1
        return self.classifier.classify(crop(gray, box, self.crop_margin))

    def _gazing(self, gray: np.ndarray, box) -> bool:
        if self.gaze_source == "naoqi":
            if self.looking is not None and self._fresh(self.looking[0]):
                return self.looking[1]
            self.gaze_stale += 1
            return False
        return self.faces.looks_at_camera(gray, box)
