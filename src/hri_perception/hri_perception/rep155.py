"""One frame's signals as the REP-155 messages of ROS4HRI's ``hri_msgs``, stamped with the image's time.

The face id stands in for the person id (one camera, one person at a time), so engagement and gaze
are per face; an empty gaze receiver is the robot, as ROS4HRI defines it.
"""

from __future__ import annotations

from hri_msgs.msg import EngagementLevel, Expression, Gaze, IdsList
from socialdqn_common.records import FrameSignals, split_ns
from std_msgs.msg import Header


def header(stamp_ns: int, frame_id: str) -> Header:
    message = Header(frame_id=frame_id)
    message.stamp.sec, message.stamp.nanosec = split_ns(stamp_ns)
    return message


def tracked_faces(signals: FrameSignals, frame_id: str) -> IdsList:
    """``/humans/faces/tracked``: the frame's face, or none."""
    return IdsList(header=header(signals.stamp_ns, frame_id), ids=[signals.face_id] if signals.face_id else [])


def expression(signals: FrameSignals, frame_id: str) -> Expression:
    """``/humans/faces/<id>/expression``: the categorical expression and its confidence (no valence/arousal)."""
    return Expression(header=header(signals.stamp_ns, frame_id), expression=signals.expression,
                      confidence=float(signals.confidence))


def engagement(signals: FrameSignals, frame_id: str) -> EngagementLevel:
    """``/humans/persons/<id>/engagement_status``."""
    return EngagementLevel(header=header(signals.stamp_ns, frame_id), level=signals.engagement)


def gaze_at_robot(signals: FrameSignals, frame_id: str) -> Gaze:
    """``/humans/interactions/gazing``: this face looks at the robot."""
    return Gaze(header=header(signals.stamp_ns, frame_id), sender=signals.face_id, receiver="")
