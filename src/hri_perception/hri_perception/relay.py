"""Simulation perception: pair each camera image with the simulator's ground truth of the same stamp.

A real detector (the robot issue) computes :class:`FrameSignals` from the image alone; in
simulation the truth arrives on its own topic, so images and truths wait here for each other.
"""

from __future__ import annotations

from collections import OrderedDict

from socialdqn_common.records import FrameSignals, GroundTruth

from hri_perception.expressions import expression_for

ENGAGED, DISENGAGED, UNKNOWN = 3, 1, 0


def signals_from_truth(truth: GroundTruth) -> FrameSignals:
    expression = expression_for(truth.face)
    if not expression:
        return FrameSignals(stamp_ns=truth.stamp_ns)
    return FrameSignals(stamp_ns=truth.stamp_ns, face_id=truth.human_id, expression=expression,
                        gazing=truth.mutual_gaze, engagement=ENGAGED if truth.engaged else DISENGAGED)


class GroundTruthRelay:
    """Emits one FrameSignals per stamp seen on both inputs; unmatched entries age out (counted)."""

    def __init__(self, max_pending: int = 64) -> None:
        self.max_pending = max_pending
        self.images: OrderedDict[int, None] = OrderedDict()
        self.truths: OrderedDict[int, GroundTruth] = OrderedDict()
        self.unmatched = 0

    def add_image(self, stamp_ns: int) -> FrameSignals | None:
        truth = self.truths.pop(stamp_ns, None)
        if truth is not None:
            return signals_from_truth(truth)
        self._push(self.images, stamp_ns, None)
        return None

    def add_truth(self, truth: GroundTruth) -> FrameSignals | None:
        if truth.stamp_ns in self.images:
            del self.images[truth.stamp_ns]
            return signals_from_truth(truth)
        self._push(self.truths, truth.stamp_ns, truth)
        return None

    def _push(self, pending: OrderedDict, key: int, value) -> None:
        pending[key] = value
        while len(pending) > self.max_pending:
            pending.popitem(last=False)
            self.unmatched += 1
