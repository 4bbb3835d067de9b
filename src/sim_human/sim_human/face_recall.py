"""The robot's measured face recall, for face labels that mean on the robot what they mean in training.

SimDRLSR labels a face whenever it is turned to the robot and closer than 12 m; on Pepper a face
exists only when hri_perception's Haar detector finds it, which depends on how many pixels the head
covers and how far it is turned. ``bench/face_recall.py`` measures that recall on real photographs
and writes ``data/face_recall.csv``; with ``SimConfig.face_labels: recall`` the simulator labels a
face turned to the robot with that probability, read at the head's height in pixels (the flat
camera's projection of ``HEAD_RADIUS_M``, as rendered) and its yaw from the camera's line of sight.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from socialdqn_common.camera import NAOQI_RESOLUTIONS

from sim_human.tables import data_dir

RESOLUTIONS = {name: (width, height) for name, (_, width, height) in NAOQI_RESOLUTIONS.items()}
QVGA_WIDTH = RESOLUTIONS["qvga"][0]
CSV_COLUMNS = ("face_height_qvga_px", "yaw_deg", "resolution", "trials", "detections", "recall")
RECALL_FILE = "face_recall.csv"


class RecallFileError(ValueError):
    """A recall file that is not a complete, consistent measurement."""


@dataclass(frozen=True)
class RecallCurve:
    """Recall on a grid of head heights (QVGA px, increasing) and yaws (degrees, increasing).

    Read bilinearly; outside the grid the nearest measured edge holds (the bench measures down to
    heads no detector finds, and up to 90 degrees, past the facing rule's 81 degrees).
    """

    heights_px: np.ndarray
    yaws_deg: np.ndarray
    recall: np.ndarray  # (len(yaws_deg), len(heights_px))

    def __call__(self, height_qvga_px: float, yaw_deg: float) -> float:
        by_yaw = [np.interp(height_qvga_px, self.heights_px, row) for row in self.recall]
        return float(np.interp(abs(yaw_deg), self.yaws_deg, by_yaw))


def _row(values: dict[str, str], line: int) -> tuple[float, float, str, int, int]:
    try:
        height, yaw = float(values["face_height_qvga_px"]), float(values["yaw_deg"])
        trials, detections, recall = int(values["trials"]), int(values["detections"]), float(values["recall"])
    except (TypeError, ValueError) as error:
        raise RecallFileError(f"line {line}: {error}") from None
    resolution = values["resolution"]
    if resolution not in RESOLUTIONS:
        raise RecallFileError(f"line {line}: resolution must be one of {tuple(RESOLUTIONS)}, not {resolution!r}")
    if not (height > 0 and 0 <= yaw <= 180 and trials > 0 and 0 <= detections <= trials):
        raise RecallFileError(f"line {line}: needs height > 0, yaw in [0, 180], trials > 0 and "
                              f"0 <= detections <= trials")
    if abs(recall - detections / trials) > 5e-4:
        raise RecallFileError(f"line {line}: recall {recall} is not detections/trials = {detections}/{trials}")
    return height, yaw, resolution, trials, detections


def load_curves(path: Path) -> dict[str, RecallCurve]:
    """One curve per camera resolution in a recall CSV; each must cover a full height x yaw grid."""
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise RecallFileError(f"{path}: columns must be {','.join(CSV_COLUMNS)}, not {reader.fieldnames}")
        cells: dict[str, dict[tuple[float, float], float]] = {}
        for line, values in enumerate(reader, start=2):
            height, yaw, resolution, trials, detections = _row(values, line)
            grid = cells.setdefault(resolution, {})
            if (height, yaw) in grid:
                raise RecallFileError(f"{path} line {line}: {resolution} height {height:g} yaw {yaw:g} repeated")
            grid[(height, yaw)] = detections / trials
    if not cells:
        raise RecallFileError(f"{path}: no measurements")
    curves = {}
    for resolution, grid in cells.items():
        heights = sorted({h for h, _ in grid})
        yaws = sorted({y for _, y in grid})
        missing = [(h, y) for y in yaws for h in heights if (h, y) not in grid]
        if missing:
            raise RecallFileError(f"{path}: {resolution} lacks height/yaw cells {missing[:3]}")
        table = np.array([[grid[(h, y)] for h in heights] for y in yaws])
        curves[resolution] = RecallCurve(np.array(heights), np.array(yaws), table)
    return curves


@cache
def shipped_curve(resolution: str) -> RecallCurve:
    """The curve of ``data/face_recall.csv`` at ``resolution`` (``qvga`` or ``vga``)."""
    path = data_dir() / RECALL_FILE
    curves = load_curves(path)
    if resolution not in curves:
        raise RecallFileError(f"{path} has no {resolution!r} measurements, only {sorted(curves)}")
    return curves[resolution]


def face_view(camera_xy: tuple[float, float], camera_yaw: float, head_xy: tuple[float, float],
              head_forward: float) -> tuple[float, float]:
    """(depth of the head along the camera's axis in m, head yaw from the line to the camera in degrees)."""
    dx, dy = head_xy[0] - camera_xy[0], head_xy[1] - camera_xy[1]
    depth = dx * math.cos(camera_yaw) + dy * math.sin(camera_yaw)
    turn = math.atan2(-dy, -dx) - head_forward
    yaw = abs(math.degrees(math.atan2(math.sin(turn), math.cos(turn))))
    return depth, yaw


def face_height_qvga_px(focal_px: float, image_width: int, depth_m: float, head_radius_m: float) -> float:
    """Height in 320x240 pixels of a head of ``head_radius_m`` at ``depth_m``, for a camera of that focal
    length (px) and width: the pinhole projection the flat camera draws the head disc with."""
    if depth_m <= 0:
        raise ValueError(f"the head must be in front of the camera, not at depth {depth_m} m")
    return 2 * head_radius_m * focal_px / depth_m * QVGA_WIDTH / image_width
