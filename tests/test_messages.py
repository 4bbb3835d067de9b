"""Records <-> socialdqn_msgs messages (socialdqn_common.messages): one mapping rule, validated decoding."""

from __future__ import annotations

import math
from dataclasses import fields
from types import SimpleNamespace

import pytest
from bagfactory import step_record
from rclpy.serialization import serialize_message
from socialdqn_common.messages import (
    MESSAGE_CLASS,
    RENAMED,
    bag_record,
    from_message,
    message_field,
    parse_message,
    to_message,
)
from socialdqn_common.records import (
    ROBOT_COMMANDS,
    SOCIAL_ACTIONS,
    STATUS_STATES,
    ActionCommand,
    ActionStatus,
    EpisodeRequest,
    FrameSignals,
    GroundTruth,
    NaoqiExpression,
    RecordError,
    RobotCommand,
    StepRecord,
)
from socialdqn_data.bag import typestore
from socialdqn_msgs import msg as wire

# values float32 holds exactly, so a round trip compares equal
RECORDS = [
    GroundTruth(stamp_ns=12_000_000_005, face="happiness", mutual_gaze=True, engaged=True, human_id="h3",
                group="positive", distance_m=2.5, camera_style="heldout", face_labels="recall"),
    FrameSignals(stamp_ns=3, face_id="fab12", expression="happy", gazing=True, engagement=3, roi=[10, 20, 30, 40],
                 confidence=0.75, image_width=320, image_height=240),
    FrameSignals(stamp_ns=4),
    RobotCommand(id="b-7", command="reset", request="a1b2c3:4"),
    ActionStatus(id="b-7", command="wave", state="finished", stamp_ns=9_500_000_000, started_ns=8_000_000_001,
                 hand_touch=False, eye_gaze=True, detail="", backend="sim", request="a1b2c3-9"),
    ActionCommand(id="a1b2c3-9", action="handshake", agent="a1b2c3"),
    EpisodeRequest(request="a1b2c3:4", episode=4, reason="terminated", agent="a1b2c3"),
    NaoqiExpression(stamp_ns=1, person_id=42, properties=[0.125, 0.5, 0.25, 0.0625, 0.0625]),
]


@pytest.mark.parametrize("record", RECORDS, ids=lambda r: type(r).__name__)
def test_every_record_round_trips_through_its_message(record) -> None:
    message = to_message(record)
    assert isinstance(message, MESSAGE_CLASS[type(record)])
    assert from_message(type(record), message) == record


def test_times_map_to_header_stamp_and_time_fields() -> None:
    status = to_message(RECORDS[4])
    assert (status.header.stamp.sec, status.header.stamp.nanosec) == (9, 500_000_000)
    assert (status.started.sec, status.started.nanosec) == (8, 1)
    truth = to_message(RECORDS[0])
    assert (truth.header.stamp.sec, truth.header.stamp.nanosec) == (12, 5)


def test_a_recorded_message_of_an_older_definition_gets_the_defaults_of_the_fields_it_lacks() -> None:
    """A bag's messages are decoded with the definition they were recorded with: a ground truth from
    before camera_style and face_labels reads as not sent. A missing field without a default is still
    refused, and a live message must have every field (one lacking some is from another build)."""
    header = SimpleNamespace(stamp=SimpleNamespace(sec=3, nanosec=7))
    old = SimpleNamespace(header=header, face="no_face", mutual_gaze=False, engaged=False, human_id="",
                          group="neutral", distance_m=4.0)
    truth = bag_record(GroundTruth, old, "socialdqn_msgs/msg/GroundTruth")
    assert (truth.stamp_ns, truth.distance_m, truth.camera_style, truth.face_labels) == (3_000_000_007, 4.0, "", "")
    with pytest.raises(RecordError, match="no field camera_style"):
        from_message(GroundTruth, old)
    del old.group
    with pytest.raises(RecordError, match="no field group"):
        bag_record(GroundTruth, old, "socialdqn_msgs/msg/GroundTruth")


def test_a_step_travels_as_the_bags_transition() -> None:
    record = step_record(2, 5, 100, q_values=[0.5, -0.25, 0.0, 1.0], epsilon=0.5, action_reward=-0.25,
                         reward=-0.25)
    message = to_message(record, camera_topic="/camera/front/image_raw", action_index=3)
    assert isinstance(message, wire.Transition)
    assert (message.action_started.sec, message.action_finished.sec) == (108, 111)
    assert [t.sec for t in message.state.stamps] == list(range(100, 108))
    assert (message.camera_topic, message.action_index) == ("/camera/front/image_raw", 3)
    assert from_message(StepRecord, message) == record


def test_every_message_field_is_a_record_field_or_named_extra() -> None:
    """The definitions and the records cannot drift: each message field has its record field."""
    extra = {wire.Transition: {"camera_topic", "action_index"}}
    for cls, message_cls in MESSAGE_CLASS.items():
        mapped = {message_field(cls, f.name).split(".")[0] for f in fields(cls)}
        assert set(message_cls.get_fields_and_field_types()) - extra.get(message_cls, set()) == mapped, cls
    assert RENAMED[StepRecord] == {"started_ns": "action_started", "finished_ns": "action_finished"}


def test_the_constants_are_the_records_vocabulary() -> None:
    def constants(message_cls: type, names: str) -> list[str]:
        return [getattr(message_cls, name) for name in names.split()]

    assert list(SOCIAL_ACTIONS) == constants(wire.ActionCommand, "WAIT LOOK WAVE HANDSHAKE")
    assert list(ROBOT_COMMANDS) == constants(wire.RobotCommand, "WAIT LOOK WAVE HANDSHAKE RESET")
    assert list(STATUS_STATES) == constants(wire.ActionStatus, "STARTED FINISHED REJECTED ABORTED")


@pytest.mark.parametrize(("message", "reason"), [
    (wire.ActionCommand(id="x-1", action="dance", agent="x"), "action_command.action must be one of"),
    (wire.ActionCommand(id="", action="wave", agent="x"), "id and agent must not be empty"),
    (wire.FrameSignals(face_id="f1", expression="", engagement=3), "face_id and expression must both be set"),
    (wire.FrameSignals(face_id="f1", expression="happy", confidence=math.nan), "confidence must be a finite number"),
    (wire.FrameSignals(engagement=9), "engagement must be 0..4"),
    (wire.ActionStatus(id="b", command="wave", state="done"), "action_status.state must be one of"),
    (wire.NaoqiExpression(properties=[0.5]), "properties must be 5 values"),
    # ids that cannot name a topic: perception's create_publisher raised and the node died
    (wire.GroundTruth(face="happiness", human_id="1abc"), "ground_truth.human_id of a face must be a letter"),
    (wire.GroundTruth(face="anger", human_id="person 1"), "ground_truth.human_id of a face must be a letter"),
    (wire.GroundTruth(face="neutral", human_id=""), "ground_truth.human_id of a face must be a letter"),
    (wire.FrameSignals(face_id="h-3", expression="happy"), "frame_signals.face_id must be a letter"),
])
def test_a_bad_message_is_refused_naming_the_field(message, reason: str) -> None:
    errors: list[RecordError] = []
    assert parse_message(_record_of(message), message, errors.append) is None
    assert reason in str(errors[0])


def _record_of(message) -> type:
    return next(cls for cls, message_cls in MESSAGE_CLASS.items() if isinstance(message, message_cls))


def test_messages_decoded_by_rosbags_read_the_same() -> None:
    """Offline, bags are decoded by rosbags: its message objects carry the same record."""
    for record in RECORDS:
        message = to_message(record)
        name = f"socialdqn_msgs/msg/{type(message).__name__}"
        decoded = typestore().deserialize_cdr(bytes(serialize_message(message)), name)
        assert from_message(type(record), decoded) == record
