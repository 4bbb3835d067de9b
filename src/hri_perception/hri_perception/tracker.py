"""Stable face ids across frames: REP-155 gives each tracked face an id that names its topics.

Only the largest face is tracked (the agent attends to one person). A Haar detector misses the
odd frame, so a face keeps its id through a few missing frames as long as it reappears where it was.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable

from hri_perception.faces import Box, iou


def new_face_id() -> str:
    """``f`` + 5 hex digits: ROS 2 name tokens (the per-face topics) must start with a letter."""
    return "f" + uuid.uuid4().hex[:5]


class FaceTracker:
    def __init__(self, min_iou: float = 0.3, max_missing: int = 3, make_id: Callable[[], str] = new_face_id) -> None:
        if not 0.0 < min_iou <= 1.0:
            raise ValueError(f"track min_iou must be in (0, 1], not {min_iou}")
        if max_missing < 0:
            raise ValueError(f"track max_missing must be >= 0, not {max_missing}")
        self.min_iou = min_iou
        self.max_missing = max_missing
        self.make_id = make_id
        self.face_id = ""
        self.box: Box | None = None
        self.missing = 0

    def update(self, box: Box | None) -> str:
        """The id of this frame's face ("" when there is none)."""
        if box is None:
            if self.box is not None:
                self.missing += 1
                if self.missing > self.max_missing:
                    self.face_id, self.box = "", None
            return ""
        if self.box is None or iou(box, self.box) < self.min_iou:
            self.face_id = self.make_id()
        self.box = box
        self.missing = 0
        return self.face_id
