"""Bags written the way the recorder writes them (its BagWriter), with consistent step records,
camera frames, frame signals and action statuses: the fixtures of the bag and export tests."""

from __future__ import annotations

from pathlib import Path

from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.messages import to_message
from socialdqn_common.records import ActionStatus, FrameSignals, GroundTruth, StateRecord, StepRecord
from socialdqn_data.bag import BagWriter, transition_message
from std_msgs.msg import String

S = 1_000_000_000
CLASSES = ["no_face", "neutral", "positive", "negative"]


def image(stamp_ns: int, value: int, size: tuple[int, int] = (320, 240)) -> bytes:
    width, height = size
    msg = Image(height=height, width=width, encoding="mono8", step=width, data=bytes([value]) * (width * height))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, S)
    return serialize_message(msg)


def step_record(episode: int, step: int, first: int, **changes) -> StepRecord:
    state = StateRecord(stamps_ns=[(first + k) * S for k in range(8)], labels=["happiness"] * 8, emotion=2)
    nxt = StateRecord(stamps_ns=[(first + 12 + k) * S for k in range(8)], labels=["happiness"] * 8, emotion=2)
    fields = dict(run="atest", episode=episode, step=step, emotion_classes=CLASSES, state=state, action="handshake",
                  q_values=[0.0, 0.1, 0.2, 0.3], epsilon=0.5, explored=True, fallback="", action_id=f"b-{step}",
                  started_ns=(first + 8) * S, finished_ns=(first + 11) * S, hand_touch=False, eye_gaze=False,
                  action_reward=-0.2, timeout_penalty=0.0, reward=-0.2, terminated=False, truncated=False,
                  next_state=nxt)
    fields.update(changes)
    return StepRecord(**fields)


def _record(writer: BagWriter, topic: str, stamp: int, record, json_records: bool) -> None:
    """A record as the recorder writes it now (its socialdqn_msgs message) or, with ``json_records``,
    as recorders before the typed topics did (JSON in a std_msgs/String)."""
    if json_records:
        writer.write_raw(topic, "std_msgs/msg/String", stamp, serialize_message(String(data=record.to_json())))
    else:
        message = to_message(record)
        writer.write_raw(topic, f"socialdqn_msgs/msg/{type(message).__name__}", stamp, serialize_message(message))


def write_bag(path: Path, records: list[StepRecord], skip_frames: set[int] = frozenset(),
              statuses: dict[str, bool] | None = None, expressions: dict[int, str] | None = None,
              json_records: bool = False, skip_signals: set[int] = frozenset(), truth_style: str | None = None,
              image_size: tuple[int, int] = (320, 240)) -> Path:
    """``expressions``: what perception saw per frame stamp (default "happy"; "" = no face);
    ``json_records``: the bag of a recorder from before the typed topics; ``skip_frames`` and
    ``skip_signals``: stamps whose image or frame signals the recorder missed; ``truth_style``: a
    simulated session's, whose ground truth names this image style and the distance labels (None: a
    camera's, without ground truth); ``image_size``: the camera's (width, height)."""
    writer = BagWriter(path)
    stamps = sorted({s for r in records for s in (*r.state.stamps_ns, *r.next_state.stamps_ns)})
    for stamp in stamps:
        if stamp not in skip_frames:
            writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", stamp, image(stamp, stamp // S % 250, image_size))
        if truth_style is not None:
            truth = GroundTruth(stamp_ns=stamp, face="happiness", mutual_gaze=False, engaged=True, human_id="f1",
                                group="positive", camera_style=truth_style, face_labels="distance")
            _record(writer, topics.SIM_GROUND_TRUTH, stamp, truth, json_records)
        if stamp in skip_signals:
            continue
        expression = (expressions or {}).get(stamp, "happy")
        signals = FrameSignals(stamp_ns=stamp, face_id="f1" if expression else "", expression=expression)
        _record(writer, topics.FRAME_SIGNALS, stamp, signals, json_records)
    for record in records:
        touch = (statuses or {}).get(record.action_id, record.hand_touch)
        status = ActionStatus(id=record.action_id, command=record.action, state="finished",
                              stamp_ns=record.finished_ns, hand_touch=touch)
        _record(writer, topics.ACTION_STATUS, record.finished_ns, status, json_records)
        writer.write_message(topics.TRANSITIONS, "socialdqn_msgs/msg/Transition", record.finished_ns,
                             transition_message(record))
    writer.close()
    return path


def chain(episode: int = 1, steps: int = 3) -> list[StepRecord]:
    return [step_record(episode, k + 1, 12 * k) for k in range(steps)]
