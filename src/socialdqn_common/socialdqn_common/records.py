"""The records the nodes exchange, as dataclasses with their validation.

They travel as ``socialdqn_msgs`` messages (:mod:`socialdqn_common.messages` maps one to the
other); ``to_json``/``from_json`` remain for bags recorded before the typed topics, where each
record was JSON in a ``std_msgs/String``. An invalid record raises :class:`RecordError` saying which
field is wrong, so a node can log it and carry on.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import MISSING, asdict, dataclass, field, fields
from functools import cache
from typing import Any, ClassVar, TypeVar, get_type_hints

from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import FACE_LABELS, NO_FACE

ROBOT_COMMANDS = (*ACTIONS, "reset")
SOCIAL_ACTIONS = ACTIONS
STATUS_STATES = ("started", "finished", "rejected", "aborted")
UINT32_MAX = 2**32 - 1


MAX_LOGGED_CHARS = 300  # of a bad message's own text: a 10 KB garbage string is not repeated in full


class RecordError(ValueError):
    """A wire record that cannot be used, with the reason."""


def capped(text: str, limit: int = MAX_LOGGED_CHARS) -> str:
    """``text`` cut to ``limit`` characters, saying how long it was (for log lines about bad input)."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters in all)"


R = TypeVar("R", bound="Record")


@cache
def _hints(cls: type) -> dict[str, Any]:
    return get_type_hints(cls)


def _check(name: str, expected: Any, value: Any) -> Any:
    origin = getattr(expected, "__origin__", None)
    if expected is bool:
        if not isinstance(value, bool):
            raise RecordError(f"{name} must be true/false, not {value!r}")
        return value
    if expected is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise RecordError(f"{name} must be an integer, not {value!r}")
        return value
    if expected is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise RecordError(f"{name} must be a finite number, not {value!r}")
        return float(value)
    if expected is str:
        if not isinstance(value, str):
            raise RecordError(f"{name} must be a string, not {value!r}")
        return value
    if origin is list:
        (inner,) = expected.__args__
        if not isinstance(value, list):
            raise RecordError(f"{name} must be a list, not {value!r}")
        return [_check(f"{name}[{i}]", inner, item) for i, item in enumerate(value)]
    if isinstance(expected, type) and issubclass(expected, Record):
        if not isinstance(value, dict):
            raise RecordError(f"{name} must be an object, not {value!r}")
        return expected.from_dict(value, name)
    raise TypeError(f"unsupported record field type {expected!r}")  # a programming error, not bad input


@dataclass
class Record:
    """Base class: JSON (de)serialisation with type checks, then the subclass's own ``validate``."""

    KIND: ClassVar[str] = "record"

    def validate(self) -> None:
        """Cross-field checks of a subclass; raise RecordError."""

    def to_json(self) -> str:
        return json.dumps(asdict(self), separators=(",", ":"))

    @classmethod
    def from_dict(cls: type[R], data: dict[str, Any], where: str | None = None) -> R:
        where = where or cls.KIND
        hints = _hints(cls)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise RecordError(f"{where}: unknown field(s) {', '.join(unknown)}")
        values = {}
        for item in fields(cls):
            if item.name in data:
                values[item.name] = _check(f"{where}.{item.name}", hints[item.name], data[item.name])
            elif item.default is MISSING and item.default_factory is MISSING:
                raise RecordError(f"{where}: missing field {item.name}")
        record = cls(**values)
        record.validate()
        return record

    @classmethod
    def from_json(cls: type[R], text: str) -> R:
        try:
            data = json.loads(text)
        except (TypeError, json.JSONDecodeError) as error:
            raise RecordError(f"{cls.KIND}: not JSON ({error})") from error
        if not isinstance(data, dict):
            raise RecordError(f"{cls.KIND}: must be a JSON object")
        return cls.from_dict(data)


FACE_ID = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")  # fullmatch: a ROS name token, as REP-155's per-face topics need


def _check_face_id(value: str, where: str) -> None:
    if not FACE_ID.fullmatch(value):
        raise RecordError(f"{where} must be a letter, then letters, digits or '_' (it names the face's REP-155 "
                          f"topics), not {capped(value)!r}")


@dataclass
class GroundTruth(Record):
    """sim_human -> hri_perception, one per camera image (same stamp): what a perfect detector would see."""

    KIND: ClassVar[str] = "ground_truth"
    stamp_ns: int
    face: str  # the face's Ekman label as the simulator shows it, or "no_face"
    mutual_gaze: bool  # engaged human and focused robot
    engaged: bool
    human_id: str
    group: str  # the simulated human's emotion group (for analysis only; perception must not use it)
    distance_m: float = 0.0
    # what drew and labelled the frame, so a bag of a simulated session says which domain its data is
    # from ("" = a sender from before these fields); a robot session has no ground truth at all
    camera_style: str = ""
    face_labels: str = ""

    def validate(self) -> None:
        if self.face != NO_FACE:  # perception names the face after the human
            _check_face_id(self.human_id, "ground_truth.human_id of a face")
        if self.face_labels not in ("", *FACE_LABELS):
            raise RecordError(f"ground_truth.face_labels must be one of {FACE_LABELS} or empty, "
                              f"not {capped(self.face_labels)!r}")


@dataclass
class FrameSignals(Record):
    """hri_perception -> agent, one per camera image (same stamp): the face/emotion/gaze of that frame."""

    KIND: ClassVar[str] = "frame_signals"
    stamp_ns: int
    face_id: str = ""  # "" = no face
    expression: str = ""  # REP-155 Expression constant; "" when there is no face
    gazing: bool = False
    engagement: int = 0  # REP-155 EngagementLevel: 0 unknown, 1 disengaged, 2 engaging, 3 engaged, 4 disengaging
    roi: list[int] = field(default_factory=list)  # face box [x, y, width, height] in image pixels; [] = unknown
    confidence: float = 0.0  # the detector's confidence in the expression, 0..1 (0 = not estimated)
    image_width: int = 0  # the frame's size, so the roi can be turned into a bearing (0 = unknown)
    image_height: int = 0

    def validate(self) -> None:
        if not 0 <= self.engagement <= 4:
            raise RecordError(f"frame_signals.engagement must be 0..4, not {self.engagement}")
        if bool(self.face_id) != bool(self.expression):
            raise RecordError("frame_signals: face_id and expression must both be set or both empty")
        if self.face_id:
            _check_face_id(self.face_id, "frame_signals.face_id")
        if self.roi and (len(self.roi) != 4 or min(self.roi) < 0 or not self.face_id):
            raise RecordError(f"frame_signals.roi must be [x, y, width, height] >= 0 of a face, not {self.roi}")
        if not 0.0 <= self.confidence <= 1.0:
            raise RecordError(f"frame_signals.confidence must be within 0..1, not {self.confidence}")
        if self.image_width < 0 or self.image_height < 0:
            raise RecordError("frame_signals: image size must be >= 0")


@dataclass
class RobotCommand(Record):
    """pepper_bridge -> backend (the sim_human node for the sim backend): run one action or reset."""

    KIND: ClassVar[str] = "robot_command"
    id: str
    command: str
    request: str = ""

    def validate(self) -> None:
        if self.command not in ROBOT_COMMANDS:
            raise RecordError(f"robot_command.command must be one of {ROBOT_COMMANDS}, not {self.command!r}")


@dataclass
class ActionStatus(Record):
    """The lifecycle of one command: started, then finished (with the window's events), or rejected/aborted."""

    KIND: ClassVar[str] = "action_status"
    id: str
    command: str
    state: str
    stamp_ns: int  # when this state was reached (robot/sim time)
    started_ns: int = 0
    hand_touch: bool = False
    eye_gaze: bool = False
    detail: str = ""
    backend: str = ""
    request: str = ""  # the id of the agent's action command or episode request this status answers

    def validate(self) -> None:
        if self.command not in ROBOT_COMMANDS:
            raise RecordError(f"action_status.command must be one of {ROBOT_COMMANDS}, not {self.command!r}")
        if self.state not in STATUS_STATES:
            raise RecordError(f"action_status.state must be one of {STATUS_STATES}, not {self.state!r}")


@dataclass
class ActionCommand(Record):
    """agent -> pepper_bridge: run one social action. ``id`` is unique across agent restarts and comes
    back as ``request`` in every status of that action, so the agent never takes another command's
    status (an earlier one's, or another agent's) for its own."""

    KIND: ClassVar[str] = "action_command"
    id: str
    action: str
    agent: str  # the sending agent instance (its run token): the bridge obeys one agent at a time

    def validate(self) -> None:
        if self.action not in SOCIAL_ACTIONS:
            raise RecordError(f"action_command.action must be one of {SOCIAL_ACTIONS}, not {self.action!r}")
        if not self.id or not self.agent:
            raise RecordError("action_command: id and agent must not be empty")


@dataclass
class EpisodeRequest(Record):
    """agent -> pepper_bridge: begin episode ``episode`` (the sim spawns a new human; the robot rests)."""

    KIND: ClassVar[str] = "episode_request"
    request: str  # unique per request (agent instance and episode): echoed in the reset's status
    episode: int
    reason: str = ""
    agent: str = ""  # the sending agent instance ("" in bags recorded before commands carried it)

    def validate(self) -> None:
        if not self.request:
            raise RecordError("episode_request: request must not be empty")


NAOQI_EXPRESSIONS = ("neutral", "happy", "surprised", "angry", "sad")  # ALFaceCharacteristics' order


@dataclass
class NaoqiExpression(Record):
    """naoqi backend -> hri_perception: the robot's own expression estimate of the person it sees."""

    KIND: ClassVar[str] = "naoqi_expression"
    stamp_ns: int
    person_id: int
    properties: list[float]  # ExpressionProperties, in NAOQI_EXPRESSIONS order, each 0..1

    def validate(self) -> None:
        if len(self.properties) != len(NAOQI_EXPRESSIONS) or not all(0.0 <= p <= 1.0 for p in self.properties):
            raise RecordError(f"naoqi_expression.properties must be {len(NAOQI_EXPRESSIONS)} values in 0..1 "
                              f"({', '.join(NAOQI_EXPRESSIONS)}), not {self.properties}")


@dataclass
class StateRecord(Record):
    KIND: ClassVar[str] = "state"
    stamps_ns: list[int]
    labels: list[str]
    emotion: int

    def validate(self) -> None:
        if len(self.stamps_ns) != len(self.labels):
            raise RecordError("state: stamps_ns and labels differ in length")


@dataclass
class StepRecord(Record):
    """agent -> recorder, once per completed step: everything a transition needs, computed by the agent."""

    KIND: ClassVar[str] = "step"
    run: str  # the agent instance (its episode numbers restart when it does)
    episode: int
    step: int
    emotion_classes: list[str]
    state: StateRecord
    action: str
    q_values: list[float]
    epsilon: float
    explored: bool
    fallback: str
    action_id: str
    started_ns: int
    finished_ns: int
    hand_touch: bool
    eye_gaze: bool
    action_reward: float
    timeout_penalty: float
    reward: float
    terminated: bool
    truncated: bool
    next_state: StateRecord

    def validate(self) -> None:
        if self.action not in SOCIAL_ACTIONS:
            raise RecordError(f"step.action must be one of {SOCIAL_ACTIONS}, not {self.action!r}")
        for state in (self.state, self.next_state):
            if not 0 <= state.emotion < len(self.emotion_classes):
                raise RecordError(f"step: emotion index {state.emotion} outside {self.emotion_classes}")
        if self.terminated and self.truncated:
            raise RecordError("step: terminated and truncated are exclusive")
        if not 1 <= self.step <= UINT32_MAX or not 0 <= self.episode <= UINT32_MAX:
            raise RecordError("step: step must be in 1..2^32-1 (1-based) and episode in 0..2^32-1")
        stamps = [self.started_ns, self.finished_ns, *self.state.stamps_ns, *self.next_state.stamps_ns]
        if any(not 0 <= stamp < 2**63 for stamp in stamps):
            raise RecordError("step: stamps must be non-negative nanoseconds below 2^63")


def stamp_ns(sec: int, nanosec: int) -> int:
    return int(sec) * 1_000_000_000 + int(nanosec)


def time_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time (rclpy or rosbags) -> int nanoseconds."""
    return stamp_ns(stamp.sec, stamp.nanosec)


def split_ns(value: int) -> tuple[int, int]:
    """ns -> (sec, nanosec) for builtin_interfaces/Time."""
    return divmod(int(value), 1_000_000_000)
