"""Wire records and bag definitions: what nodes exchange must round-trip, and bad input must fail loudly.

A node logs a RecordError and carries on, so every malformed record has to raise it (never a
KeyError/TypeError) with a message that names the offending field.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from socialdqn_common.definitions import MESSAGES, definition, definitions, type_name
from socialdqn_common.records import (
    ROBOT_COMMANDS,
    STATUS_STATES,
    ActionStatus,
    EpisodeRequest,
    FrameSignals,
    GroundTruth,
    Record,
    RecordError,
    RobotCommand,
    StateRecord,
    StepRecord,
    split_ns,
    stamp_ns,
)

MSG_DEFS = Path(__file__).resolve().parents[1] / "msg_defs"
CLASSES = ["no_face", "neutral", "positive", "negative"]


def state_dict(emotion: int = 1, stamp: int = 1_000) -> dict[str, Any]:
    return {"stamps_ns": [stamp + i for i in range(8)], "labels": ["neutral"] * 8, "emotion": emotion}


def step_dict(**overrides: Any) -> dict[str, Any]:
    """A valid StepRecord as a JSON object; ``overrides`` replace fields."""
    data: dict[str, Any] = {
        "run": "a1b2c3", "episode": 3, "step": 1, "emotion_classes": list(CLASSES), "state": state_dict(),
        "action": "wave", "q_values": [0.1, -0.2, 0.3, 0.4], "epsilon": 0.5, "explored": False,
        "fallback": "", "action_id": "abc123-1", "started_ns": 10, "finished_ns": 20, "hand_touch": False,
        "eye_gaze": True, "action_reward": 0.0, "timeout_penalty": 0.0, "reward": 0.0,
        "terminated": False, "truncated": False, "next_state": state_dict(emotion=2, stamp=2_000),
    }
    data.update(overrides)
    return data


def dumps(data: dict[str, Any]) -> str:
    return json.dumps(data)


SAMPLES: list[Record] = [
    GroundTruth(stamp_ns=123, face="enjoyment", mutual_gaze=True, engaged=True, human_id="fab12",
                group="positive", distance_m=1.25),
    GroundTruth(stamp_ns=0, face="no_face", mutual_gaze=False, engaged=False, human_id="f0000", group="neutral"),
    FrameSignals(stamp_ns=5),
    FrameSignals(stamp_ns=6, face_id="fab12", expression="happy", gazing=True, engagement=3),
    RobotCommand(id="tok-1", command="handshake"),
    RobotCommand(id="tok-2", command="reset", request="agent-7/ep3"),
    ActionStatus(id="tok-1", command="wave", state="finished", stamp_ns=9, started_ns=3, hand_touch=True,
                 eye_gaze=True, detail="", backend="sim", request=""),
    EpisodeRequest(request="agent-7/ep3", episode=3, reason="new episode"),
    StateRecord(stamps_ns=[1, 2], labels=["no_face", "neutral"], emotion=1),
    StepRecord.from_dict(step_dict()),
]


@pytest.mark.parametrize("record", SAMPLES, ids=lambda record: type(record).__name__)
def test_round_trip(record: Record) -> None:
    """to_json -> from_json gives an equal record, and the JSON is a flat object of the dataclass fields."""
    text = record.to_json()
    assert isinstance(json.loads(text), dict)
    assert type(record).from_json(text) == record


def test_step_record_round_trip_keeps_nested_states() -> None:
    """Nested StateRecords come back as StateRecords (not dicts), so the recorder can use them directly."""
    record = StepRecord.from_json(dumps(step_dict()))
    assert isinstance(record.state, StateRecord) and isinstance(record.next_state, StateRecord)
    assert record.next_state.emotion == 2
    assert StepRecord.from_json(record.to_json()) == record


def test_integer_given_for_float_is_accepted_as_float() -> None:
    """JSON writers drop '.0'; a float field must still take an integer and store a float."""
    truth = GroundTruth.from_json(dumps({"stamp_ns": 1, "face": "neutral", "mutual_gaze": False, "engaged": False,
                                         "human_id": "f1", "group": "neutral", "distance_m": 2}))
    assert truth.distance_m == 2.0 and isinstance(truth.distance_m, float)


def test_defaults_fill_optional_fields() -> None:
    """Optional fields may be left out on the wire."""
    assert FrameSignals.from_json('{"stamp_ns": 4}') == FrameSignals(stamp_ns=4)
    assert RobotCommand.from_json('{"id": "x", "command": "wait"}').request == ""


@pytest.mark.parametrize("text", ["not json", "{", "", "{'a': 1}"])
def test_not_json(text: str) -> None:
    """Garbage on the topic is a RecordError naming the record kind, not a JSONDecodeError."""
    with pytest.raises(RecordError, match="robot_command: not JSON"):
        RobotCommand.from_json(text)


def test_none_is_not_json() -> None:
    """A missing payload (None) is also reported as not JSON."""
    with pytest.raises(RecordError, match="not JSON"):
        EpisodeRequest.from_json(None)  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["[]", "3", '"wave"', "null", "true"])
def test_not_an_object(text: str) -> None:
    """Valid JSON that is not an object is rejected before field checks."""
    with pytest.raises(RecordError, match="episode_request: must be a JSON object"):
        EpisodeRequest.from_json(text)


def test_unknown_field_is_named() -> None:
    """A typo in a field name must not be silently dropped."""
    with pytest.raises(RecordError, match=r"robot_command: unknown field\(s\) comand"):
        RobotCommand.from_json(dumps({"id": "x", "command": "wave", "comand": "wave"}))


def test_unknown_fields_are_all_listed_sorted() -> None:
    """Every unknown field is listed, in a stable order."""
    with pytest.raises(RecordError, match=r"unknown field\(s\) a, z"):
        FrameSignals.from_json(dumps({"stamp_ns": 1, "z": 1, "a": 2}))


def test_missing_required_field_is_named() -> None:
    """A required field left out is reported by name."""
    with pytest.raises(RecordError, match="episode_request: missing field episode"):
        EpisodeRequest.from_json(dumps({"request": "r"}))


def test_nested_missing_field_names_the_path() -> None:
    """Errors inside a nested record say where it sits (step.state)."""
    state = state_dict()
    del state["labels"]
    with pytest.raises(RecordError, match="step.state: missing field labels"):
        StepRecord.from_json(dumps(step_dict(state=state)))


def test_nested_unknown_field_names_the_path() -> None:
    """An unknown field inside next_state is reported with its path."""
    state = {**state_dict(), "extra": 1}
    with pytest.raises(RecordError, match=r"step.next_state: unknown field\(s\) extra"):
        StepRecord.from_json(dumps(step_dict(next_state=state)))


@pytest.mark.parametrize(
    ("cls", "data", "field"),
    [
        (GroundTruth, {"stamp_ns": "1", "face": "neutral", "mutual_gaze": False, "engaged": False,
                       "human_id": "f", "group": "neutral"}, "ground_truth.stamp_ns"),
        (GroundTruth, {"stamp_ns": 1.5, "face": "neutral", "mutual_gaze": False, "engaged": False,
                       "human_id": "f", "group": "neutral"}, "ground_truth.stamp_ns"),
        (GroundTruth, {"stamp_ns": 1, "face": 3, "mutual_gaze": False, "engaged": False,
                       "human_id": "f", "group": "neutral"}, "ground_truth.face"),
        (GroundTruth, {"stamp_ns": 1, "face": "neutral", "mutual_gaze": 1, "engaged": False,
                       "human_id": "f", "group": "neutral"}, "ground_truth.mutual_gaze"),
        (GroundTruth, {"stamp_ns": 1, "face": "neutral", "mutual_gaze": False, "engaged": False,
                       "human_id": "f", "group": "neutral", "distance_m": "1.0"}, "ground_truth.distance_m"),
        (EpisodeRequest, {"request": "r", "episode": True}, "episode_request.episode"),
        (EpisodeRequest, {"request": None, "episode": 1}, "episode_request.request"),
        (FrameSignals, {"stamp_ns": 1, "engagement": False}, "frame_signals.engagement"),
        (StateRecord, {"stamps_ns": 5, "labels": [], "emotion": 0}, "state.stamps_ns"),
        (StateRecord, {"stamps_ns": [1, True], "labels": ["a", "b"], "emotion": 0}, r"state.stamps_ns\[1\]"),
        (StateRecord, {"stamps_ns": [1], "labels": [7], "emotion": 0}, r"state.labels\[0\]"),
        (StepRecord, step_dict(state=[1, 2]), "step.state must be an object"),
        (StepRecord, step_dict(explored=0), "step.explored"),
        (StepRecord, step_dict(q_values=[0.1, "x"]), r"step.q_values\[1\]"),
        (StepRecord, step_dict(state={**state_dict(), "emotion": 1.0}), "step.state.emotion"),
    ],
)
def test_wrong_type_is_named(cls: type[Record], data: dict[str, Any], field: str) -> None:
    """Wrong JSON types (including bool for int and int for bool) are rejected with the field's path."""
    with pytest.raises(RecordError, match=field):
        cls.from_json(dumps(data))


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_float_is_rejected(value: str) -> None:
    """Python's json accepts NaN/Infinity literals; a reward or distance must still be finite."""
    text = dumps(step_dict(reward=0.0)).replace('"reward": 0.0', f'"reward": {value}')
    with pytest.raises(RecordError, match="step.reward must be a finite number"):
        StepRecord.from_json(text)


def test_non_finite_float_in_list_is_rejected() -> None:
    """NaN inside q_values is caught element by element."""
    text = dumps(step_dict()).replace('"q_values": [0.1,', '"q_values": [NaN,')
    with pytest.raises(RecordError, match=r"step.q_values\[0\] must be a finite number"):
        StepRecord.from_json(text)


def test_bool_is_not_a_float() -> None:
    """``true`` is a JSON bool, not the number 1, for float fields too."""
    with pytest.raises(RecordError, match="step.epsilon"):
        StepRecord.from_json(dumps(step_dict(epsilon=True)))


@pytest.mark.parametrize("command", ["dance", "", "WAVE"])
def test_robot_command_rejects_unknown_command(command: str) -> None:
    """Only the five commands a backend knows may be sent."""
    with pytest.raises(RecordError, match="robot_command.command"):
        RobotCommand.from_json(dumps({"id": "x", "command": command}))


@pytest.mark.parametrize("command", ROBOT_COMMANDS)
@pytest.mark.parametrize("state", STATUS_STATES)
def test_action_status_accepts_every_command_and_state(command: str, state: str) -> None:
    """Every command/state pair of the lifecycle is valid."""
    status = ActionStatus(id="x", command=command, state=state, stamp_ns=1)
    assert ActionStatus.from_json(status.to_json()) == status


def test_action_status_rejects_bad_command_and_state() -> None:
    """Bad enum values in a status are named."""
    base = {"id": "x", "command": "wave", "state": "finished", "stamp_ns": 1}
    with pytest.raises(RecordError, match="action_status.command"):
        ActionStatus.from_json(dumps({**base, "command": "jump"}))
    with pytest.raises(RecordError, match="action_status.state"):
        ActionStatus.from_json(dumps({**base, "state": "done"}))


@pytest.mark.parametrize(("labels", "accepted"), [("recall", True), ("distance", True), ("", True),
                                                  ("haar", False), ("Recall", False)])
def test_ground_truth_names_a_face_labelling_rule_or_none(labels: str, accepted: bool) -> None:
    data = {"stamp_ns": 1, "face": "neutral", "mutual_gaze": False, "engaged": False, "human_id": "f",
            "group": "neutral", "face_labels": labels}
    if accepted:
        assert GroundTruth.from_json(dumps(data)).face_labels == labels
    else:
        with pytest.raises(RecordError, match="ground_truth.face_labels must be one of"):
            GroundTruth.from_json(dumps(data))


@pytest.mark.parametrize("engagement", [-1, 5])
def test_frame_signals_engagement_range(engagement: int) -> None:
    """REP-155 EngagementLevel is 0..4."""
    with pytest.raises(RecordError, match="frame_signals.engagement must be 0..4"):
        FrameSignals.from_json(dumps({"stamp_ns": 1, "engagement": engagement}))


@pytest.mark.parametrize("data", [{"face_id": "f1"}, {"expression": "happy"}])
def test_frame_signals_face_and_expression_go_together(data: dict[str, str]) -> None:
    """A face without an expression (or vice versa) is inconsistent."""
    with pytest.raises(RecordError, match="face_id and expression"):
        FrameSignals.from_json(dumps({"stamp_ns": 1, **data}))


def test_state_record_lengths_must_match() -> None:
    """Each referenced image needs its label."""
    with pytest.raises(RecordError, match="stamps_ns and labels differ"):
        StateRecord.from_json(dumps({"stamps_ns": [1, 2], "labels": ["a"], "emotion": 0}))


@pytest.mark.parametrize(("where", "emotion"), [("state", 4), ("state", -1), ("next_state", 9)])
def test_step_emotion_index_out_of_range(where: str, emotion: int) -> None:
    """The emotion index must name one of emotion_classes, in both states."""
    with pytest.raises(RecordError, match=f"step: emotion index {emotion} outside"):
        StepRecord.from_json(dumps(step_dict(**{where: state_dict(emotion=emotion)})))


def test_step_emotion_index_last_class_is_valid() -> None:
    """The bound is exclusive: the last class index is fine."""
    assert StepRecord.from_json(dumps(step_dict(state=state_dict(emotion=3)))).state.emotion == 3


def test_step_terminated_and_truncated_are_exclusive() -> None:
    """A step ends an episode one way or the other, not both."""
    with pytest.raises(RecordError, match="terminated and truncated are exclusive"):
        StepRecord.from_json(dumps(step_dict(terminated=True, truncated=True)))
    assert StepRecord.from_json(dumps(step_dict(terminated=True))).terminated
    assert StepRecord.from_json(dumps(step_dict(truncated=True))).truncated


@pytest.mark.parametrize("step", [0, -1, 2**33])
def test_step_is_one_based_and_fits_uint32(step: int) -> None:
    """Steps count from 1 and must fit Transition.step (uint32), or the recorder could not encode them."""
    with pytest.raises(RecordError, match="1-based"):
        StepRecord.from_json(dumps(step_dict(step=step)))


@pytest.mark.parametrize("field", [{"episode": -1}, {"episode": 2**32}, {"started_ns": 2**70}, {"finished_ns": -5}])
def test_step_numbers_and_stamps_must_fit_the_bag_types(field: dict) -> None:
    with pytest.raises(RecordError, match="step: "):
        StepRecord.from_json(dumps(step_dict(**field)))


@pytest.mark.parametrize("action", ["reset", "dance"])
def test_step_action_must_be_a_robot_action(action: str) -> None:
    """A step records one of the four agent actions; reset is not one."""
    with pytest.raises(RecordError, match="step.action"):
        StepRecord.from_json(dumps(step_dict(action=action)))


@pytest.mark.parametrize("value", [0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789])
def test_stamp_split_round_trip(value: int) -> None:
    """ns <-> builtin_interfaces/Time (sec, nanosec) is lossless."""
    sec, nanosec = split_ns(value)
    assert 0 <= nanosec < 1_000_000_000
    assert stamp_ns(sec, nanosec) == value


def test_definitions_dependency_order() -> None:
    """rosbags needs StateRef registered before Transition, which uses it."""
    names = [name for name in definitions() if name.startswith("socialdqn_msgs/")]
    assert names.index("socialdqn_msgs/msg/StateRef") < names.index("socialdqn_msgs/msg/Transition")
    assert names == [type_name(message) for message in MESSAGES]


def test_definitions_match_msg_defs() -> None:
    """The packaged definitions are exactly the workspace's msg_defs/<package>/msg/*.msg files."""
    on_disk = {f"{path.parents[1].name}/msg/{path.stem}": path.read_text()
               for package in ("socialdqn_msgs", "hri_msgs")
               for path in sorted((MSG_DEFS / package / "msg").glob("*.msg"))}
    assert definitions() == on_disk
    for message in MESSAGES:
        assert definition(message) == (MSG_DEFS / "socialdqn_msgs" / "msg" / f"{message}.msg").read_text()


def test_transition_definition_uses_state_ref() -> None:
    """Transition embeds StateRef by its short name, which is why the order matters."""
    assert "\nStateRef state\n" in definitions()["socialdqn_msgs/msg/Transition"]

