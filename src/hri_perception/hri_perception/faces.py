"""Haar-cascade face detection and a frontal-face gaze proxy, from the cascades shipped in OpenCV 4.x.

The stack runs offline on a laptop next to the robot, so it uses what the opencv wheel carries
(``cv2.data.haarcascades``) rather than a downloaded DNN. The robot runs it on the top camera's
640x480 mode with the cascade's smallest window (hri_perception_robot.yaml): heads about 20 px high at
320x240 (3.3 m away) are found there, against about 40 px (1.7 m) at 320x240 (bench/face_recall.py);
bench/perception_speed.py measures what a frame costs against the 100 ms a 10 fps camera allows.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

Box = tuple[int, int, int, int]  # x, y, width, height in image pixels

FACE_CASCADE = "haarcascade_frontalface_default.xml"
EYE_CASCADE = "haarcascade_eye.xml"
# The upper half of a face box is resized to this width before the eye search: the eye cascade's
# window is 20x20, larger than the eyes of a face at 1.5 m in a QVGA frame (~6 px).
EYE_ROI_WIDTH = 100


class CascadeError(RuntimeError):
    """A Haar cascade that cannot be loaded (missing file, or an OpenCV build without cascades)."""


def cascade_dir() -> Path:
    try:
        return Path(cv2.data.haarcascades)
    except AttributeError:
        raise CascadeError("this OpenCV has no cv2.data.haarcascades; install opencv-python-headless>=4.12,<5 "
                           "(5.x ships no Haar cascades)") from None


def load_cascade(name: str, directory: Path | None = None) -> cv2.CascadeClassifier:
    """A loaded cascade, or CascadeError: an empty classifier would silently find nothing."""
    path = (directory or cascade_dir()) / name
    if not path.is_file():
        raise CascadeError(f"Haar cascade {path} not found (opencv-python-headless 4.x ships it)")
    cascade = cv2.CascadeClassifier(str(path))
    if cascade.empty():
        raise CascadeError(f"Haar cascade {path} could not be loaded")
    return cascade


def area(box: Box) -> int:
    return box[2] * box[3]


class FaceDetector:
    """Frontal faces in a grey frame, largest first, plus the frontal gaze proxy."""

    def __init__(self, scale_factor: float = 1.2, min_neighbors: int = 5, min_size: int = 30,
                 directory: Path | None = None) -> None:
        if scale_factor <= 1.0:
            raise ValueError(f"haar scale_factor must be > 1, not {scale_factor}")
        if min_neighbors < 0:
            raise ValueError(f"haar min_neighbors must be >= 0, not {min_neighbors}")
        if min_size < 1:
            raise ValueError(f"haar min_size must be >= 1 pixel, not {min_size}")
        self.scale_factor = float(scale_factor)
        self.min_neighbors = int(min_neighbors)
        self.min_size = int(min_size)
        self.faces = load_cascade(FACE_CASCADE, directory)
        self.eyes = load_cascade(EYE_CASCADE, directory)

    def detect(self, gray: np.ndarray) -> list[Box]:
        """Face boxes, the best supported first (:meth:`detect_supported`)."""
        return [box for box, _ in self.detect_supported(gray)]

    def detect_supported(self, gray: np.ndarray) -> list[tuple[Box, int]]:
        """Face boxes with their support, the best supported first: a real face gathers many overlapping
        cascade windows, a false one a few (at min_neighbors 3 a false box can be larger than the face);
        the largest among equals, as the person the robot attends to is the nearest."""
        found, support = self.faces.detectMultiScale2(gray, scaleFactor=self.scale_factor,
                                                      minNeighbors=self.min_neighbors,
                                                      minSize=(self.min_size, self.min_size))
        boxes = [((int(x), int(y), int(w), int(h)), int(n)) for (x, y, w, h), n in zip(found, support, strict=True)]
        return sorted(boxes, key=lambda pair: (pair[1], area(pair[0])), reverse=True)

    def looks_at_camera(self, gray: np.ndarray, box: Box) -> bool:
        """Frontal-face gaze proxy: both eyes found in the upper half of a frontal face box.

        A stand-in for ALGazeAnalysis' IsLookingAtRobot: the frontal cascade only fires on faces
        turned towards the camera, and requiring an eye on each side rejects faces turned away or
        partly occluded. It does not estimate where the eyes point.
        """
        x, y, w, h = box
        upper = gray[y:y + h // 2, x:x + w]
        if upper.size == 0:
            return False
        scale = EYE_ROI_WIDTH / upper.shape[1]
        upper = cv2.resize(upper, (EYE_ROI_WIDTH, max(1, round(upper.shape[0] * scale))),
                           interpolation=cv2.INTER_LINEAR)
        half = EYE_ROI_WIDTH // 2
        eyes = self.eyes.detectMultiScale(upper, scaleFactor=1.1, minNeighbors=3, minSize=(15, 15),
                                          maxSize=(half, half))
        centres = [ex + ew / 2 for ex, _, ew, _ in eyes]
        return any(c < half for c in centres) and any(c >= half for c in centres)


def crop(gray: np.ndarray, box: Box, margin: float = 0.1) -> np.ndarray:
    """The face box grown by ``margin`` of its size on every side (edge pixels repeated past the frame),
    as fer crops before classifying."""
    x, y, w, h = box
    pad = int(round(margin * max(w, h)))
    grown = cv2.copyMakeBorder(gray, pad, pad, pad, pad, cv2.BORDER_REPLICATE) if pad else gray
    return grown[y:y + h + 2 * pad, x:x + w + 2 * pad]


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two boxes (0 when they do not overlap)."""
    ix = max(0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = area(a) + area(b) - inter
    return inter / union if union > 0 else 0.0
