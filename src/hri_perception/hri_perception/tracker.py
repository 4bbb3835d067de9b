"""Stable face ids across frames: REP-155 gives each tracked face an id that names its topics.

One face is tracked (the agent attends to one person): the detector's first (best supported, then
largest), and then that face for as long as it is found, unless the first is clearly better: more
than twice as well supported (a real face beside a false box) or more than twice its size (someone
clearly nearer). Taking the first box of each frame made two similar faces swap ids frame by frame,
and mixed two people's expressions in one state. A Haar detector misses the odd frame, so a face
keeps its id through a few frames without it, whether another face is seen meanwhile or none.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence

from hri_perception.faces import Box, area, iou

CLEARLY_BETTER = 2.0  # the first face takes over with this many times the tracked one's support or area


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

    def update(self, boxes: Sequence[Box], support: Sequence[int] | None = None) -> tuple[Box | None, str]:
        """This frame's face among the detector's ``boxes`` (best first; ``support``: each one's cascade
        windows) and its id; (None, "") for none, or while the tracked face is briefly missed."""
        if not boxes:
            self._missed()
            return None, ""
        box = boxes[0]
        if self.box is not None:
            overlap, index = max((iou(b, self.box), i) for i, b in enumerate(boxes))
            if overlap < self.min_iou:  # not seen this frame: hold its id a few frames before another's
                if self.missing < self.max_missing:
                    self.missing += 1
                    return None, ""
            else:
                same = boxes[index]
                better = area(box) > CLEARLY_BETTER * area(same) or (
                    support is not None and support[0] > CLEARLY_BETTER * support[index])
                if not better:
                    box = same
        if self.box is None or iou(box, self.box) < self.min_iou:
            self.face_id = self.make_id()
        self.box = box
        self.missing = 0
        return box, self.face_id

    def _missed(self) -> None:
        if self.box is not None:
            self.missing += 1
            if self.missing > self.max_missing:
                self.face_id, self.box = "", None
