"""Records <-> the ``socialdqn_msgs`` messages that carry them on the wire and in bags.

One rule for every record, so the message definitions (``msg_defs/socialdqn_msgs/msg/``) and the
records (:mod:`socialdqn_common.records`, where the validation lives) cannot drift apart field by
field: a record's ``stamp_ns`` is the message's ``header.stamp``, any other ``<name>_ns`` its
``builtin_interfaces/Time <name>``, ``stamps_ns`` its ``Time[] stamps``, a nested record a nested
message, and every other field keeps its name. ``StepRecord`` travels as a ``Transition``, whose
field names are the bag's (``action_started``, ``action_finished``) and which adds the camera topic
and the action's index.

Decoding goes through ``Record.from_dict``, so a message is checked exactly as a JSON record was
(finite numbers, known actions, cross-field rules) and a bad one raises :class:`RecordError`. It
reads any object with the message's attributes: rclpy's classes or rosbags' (offline, from bags).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import MISSING, fields
from typing import Any, TypeVar

from builtin_interfaces.msg import Time
from socialdqn_msgs import msg as wire

from socialdqn_common.records import (
    ActionCommand,
    ActionStatus,
    EpisodeRequest,
    FrameSignals,
    GroundTruth,
    NaoqiExpression,
    Record,
    RecordError,
    RobotCommand,
    StateRecord,
    StepRecord,
    _hints,
    capped,
    split_ns,
    stamp_ns,
)

R = TypeVar("R", bound=Record)

MESSAGE_CLASS: dict[type[Record], type] = {
    GroundTruth: wire.GroundTruth,
    FrameSignals: wire.FrameSignals,
    RobotCommand: wire.RobotCommand,
    ActionStatus: wire.ActionStatus,
    ActionCommand: wire.ActionCommand,
    EpisodeRequest: wire.EpisodeRequest,
    NaoqiExpression: wire.NaoqiExpression,
    StateRecord: wire.StateRef,
    StepRecord: wire.Transition,
}
RENAMED = {StepRecord: {"started_ns": "action_started", "finished_ns": "action_finished"}}


def message_field(cls: type[Record], name: str) -> str:
    """The message attribute path of a record field: ``stamp_ns`` -> ``header.stamp`` and so on."""
    if name in RENAMED.get(cls, {}):
        return RENAMED[cls][name]
    if name == "stamp_ns":
        return "header.stamp"
    return name.removesuffix("_ns")


def _time(value: int) -> Time:
    sec, nanosec = split_ns(value)
    return Time(sec=sec, nanosec=nanosec)


def to_message(record: Record, **extra: Any) -> Any:
    """The rclpy message of ``record``; ``extra`` sets fields the record does not have (Transition's
    ``camera_topic`` and ``action_index``)."""
    cls = type(record)
    message = MESSAGE_CLASS[cls]()
    for item in fields(cls):
        value = getattr(record, item.name)
        path = message_field(cls, item.name)
        if item.name == "stamps_ns":
            value = [_time(v) for v in value]
        elif item.name.endswith("_ns"):
            value = _time(value)
        elif isinstance(value, Record):
            value = to_message(value)
        target, _, leaf = path.rpartition(".")
        setattr(_resolve(message, target), leaf, value)
    for name, value in extra.items():
        setattr(message, name, value)
    return message


def _resolve(message: Any, path: str) -> Any:
    for part in filter(None, path.split(".")):
        message = getattr(message, part)
    return message


def _plain(value: Any) -> Any:
    """Message values as the JSON types the records check: lists for sequences, ns for times."""
    if hasattr(value, "sec") and hasattr(value, "nanosec"):
        return stamp_ns(value.sec, value.nanosec)
    if hasattr(value, "tolist"):  # numpy arrays (rosbags)
        return value.tolist()
    if isinstance(value, list | tuple) or type(value).__name__ == "array":  # array.array (rclpy)
        return [_plain(item) for item in value]
    return value


def _as_dict(cls: type[Record], message: Any, recorded: bool = False) -> dict[str, Any]:
    """The record's fields of ``message``. With ``recorded`` (a bag's message, decoded with the definition
    it was recorded with) a field with a default may be absent, from before it existed, and gets the
    default; a live message lacking one comes from a build of other interfaces and is refused."""
    data: dict[str, Any] = {}
    for item in fields(cls):
        path = message_field(cls, item.name)
        try:
            value = _resolve(message, path)
        except AttributeError as error:
            if recorded and (item.default is not MISSING or item.default_factory is not MISSING):
                continue
            raise RecordError(f"{cls.KIND}: the message has no field {path}") from error
        nested = _nested_record(cls, item.name)
        data[item.name] = _as_dict(nested, value, recorded) if nested else _plain(value)
    return data


def _nested_record(cls: type[Record], name: str) -> type[Record] | None:
    hint = _hints(cls)[name]
    return hint if isinstance(hint, type) and issubclass(hint, Record) else None


def from_message(cls: type[R], message: Any) -> R:
    """The validated record a message carries; RecordError saying which field is wrong."""
    return cls.from_dict(_as_dict(cls, message))


def parse_message(cls: type[R], message: Any, on_error: Callable[[RecordError], None]) -> R | None:
    """``from_message``, or None after handing the reason to ``on_error`` (a node's log)."""
    try:
        return from_message(cls, message)
    except RecordError as error:
        on_error(RecordError(capped(str(error))))
        return None


JSON_TYPE = "std_msgs/msg/String"  # how every record travelled before the typed topics (2026-12-16)


def bag_record(cls: type[R], message: Any, msgtype: str) -> R:
    """The record of a message read from a bag: a ``socialdqn_msgs`` message, or in bags recorded
    before the typed topics the JSON record inside a ``std_msgs/String``; fields added since it was
    recorded get their defaults; RecordError if invalid."""
    if msgtype == JSON_TYPE:
        return cls.from_json(message.data)
    return cls.from_dict(_as_dict(cls, message, recorded=True))
