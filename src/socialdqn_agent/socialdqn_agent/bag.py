"""rosbag2 bags with MCAP storage: the typestore with our bag-only types, writing, and recovery.

Written with ``rosbags`` (metadata.yaml version 9, zstd-compressed MCAP chunks), so a robot laptop
reads them with ``ros2 bag info``/``play`` and this machine with ``rosbags`` or ``mcap``.
"""

from __future__ import annotations

import importlib
import struct
from collections import Counter
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from sim_human.robot import ACTIONS
from socialdqn_msgs import topics
from socialdqn_msgs.definitions import definitions, type_name
from socialdqn_msgs.records import StateRecord, StepRecord, split_ns

TRANSITION_TYPE = type_name("Transition")
STATEREF_TYPE = type_name("StateRef")

# What the recorder subscribes to by default: topic -> ROS type.
RECORDED_TOPICS: dict[str, str] = {
    topics.CAMERA: "sensor_msgs/msg/Image",
    topics.SIM_GROUND_TRUTH: "std_msgs/msg/String",
    topics.HAND_TOUCH: "std_msgs/msg/Bool",
    topics.LOOKING_AT_ROBOT: "std_msgs/msg/Bool",  # robot sessions (naoqi backend)
    topics.NAOQI_EXPRESSION: "std_msgs/msg/String",  # robot sessions with face_characteristics
    topics.FRAME_SIGNALS: "std_msgs/msg/String",
    topics.FACES_TRACKED: "std_msgs/msg/String",
    topics.GAZING: "std_msgs/msg/String",
    topics.ACTION: "std_msgs/msg/String",
    topics.Q_VALUES: "std_msgs/msg/Float32MultiArray",
    topics.ACTION_STATUS: "std_msgs/msg/String",
    topics.EPISODE: "std_msgs/msg/String",
    topics.STEP: "std_msgs/msg/String",
}


class BagError(ValueError):
    """A bag that cannot be read or written as asked, with the reason."""


@cache
def typestore() -> Typestore:
    """ROS 2 Jazzy types plus ``socialdqn_msgs`` (from ``msg_defs/``)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for name, text in definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def ros_message_class(msgtype: str) -> type:
    """``sensor_msgs/msg/Image`` -> the rclpy message class (no rosidl_runtime_py on this stack)."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class BagWriter:
    """One bag folder; connections are created on first use. ``flush`` bounds what a SIGKILL loses."""

    def __init__(self, path: Path, compression: str = "zstd") -> None:
        if compression not in ("zstd", "none"):
            raise BagError(f"compression must be zstd or none, not {compression!r}")
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists; bags are never overwritten")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.store = typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == "zstd":  # MCAP chunk compression, which every MCAP reader understands
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.connections: dict[str, Any] = {}
        self.counts: Counter[str] = Counter()

    def _connection(self, topic: str, msgtype: str) -> Any:
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)
        return self.connections[topic]

    def write_raw(self, topic: str, msgtype: str, t_ns: int, data: bytes) -> None:
        self.writer.write(self._connection(topic, msgtype), t_ns, data)
        self.counts[topic] += 1

    def write_message(self, topic: str, msgtype: str, t_ns: int, message: Any) -> None:
        self.write_raw(topic, msgtype, t_ns, self.store.serialize_cdr(message, msgtype))

    def flush(self) -> None:
        """Close the pending MCAP chunk and flush it to disk (rosbags 0.11 keeps up to 1 MiB in memory)."""
        storage = self.writer.storage
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def close(self) -> None:
        self.writer.close()


def _time(store: Typestore, value_ns: int) -> Any:
    sec, nanosec = split_ns(value_ns)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _state_ref(store: Typestore, state: StateRecord) -> Any:
    return store.types[STATEREF_TYPE](stamps=[_time(store, s) for s in state.stamps_ns], labels=list(state.labels),
                                      emotion=state.emotion)


def transition_message(record: StepRecord, camera_topic: str = topics.CAMERA) -> Any:
    """A StepRecord from the agent as the bag's ``socialdqn_msgs/msg/Transition``."""
    store = typestore()
    return store.types[TRANSITION_TYPE](
        run=record.run, episode=record.episode, step=record.step, camera_topic=camera_topic,
        emotion_classes=list(record.emotion_classes), state=_state_ref(store, record.state),
        action=record.action, action_index=ACTIONS.index(record.action),
        q_values=np.asarray(record.q_values, np.float32), epsilon=record.epsilon, explored=record.explored,
        fallback=record.fallback, action_id=record.action_id, action_started=_time(store, record.started_ns),
        action_finished=_time(store, record.finished_ns), hand_touch=record.hand_touch, eye_gaze=record.eye_gaze,
        action_reward=record.action_reward, timeout_penalty=record.timeout_penalty, reward=record.reward,
        terminated=record.terminated, truncated=record.truncated, next_state=_state_ref(store, record.next_state))


def find_mcap(bag: Path) -> Path:
    files = sorted(Path(bag).glob("*.mcap"))
    if not files:
        raise BagError(f"{bag}: no .mcap file")
    return files[0]


def recover_bag(bag: Path, output: Path | None = None) -> tuple[Path, Counter[str]]:
    """Rewrite a bag whose recorder was killed (no metadata.yaml, no MCAP summary) as a complete bag.

    Reads the MCAP stream record by record up to the last complete chunk; returns the new bag
    folder (default ``<bag>-recovered``) and the per-topic message counts.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    bag = Path(bag)
    source = find_mcap(bag)
    output = Path(output) if output else bag.with_name(bag.name + "-recovered")
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    writer = BagWriter(output)
    try:
        with open(source, "rb") as handle:
            try:
                for record in StreamReader(handle, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas[record.schema_id])
                    elif isinstance(record, Message) and record.channel_id in channels:
                        topic, msgtype = channels[record.channel_id]
                        writer.write_raw(topic, msgtype, record.log_time, record.data)
            except (McapError, EOFError, ValueError, KeyError, struct.error):
                pass  # the torn tail of a killed recording (in a chunk or an index): everything before it is kept
    finally:
        writer.close()
    return output, writer.counts


def bag_summary(bag: Path) -> str:
    """What ``ros2 bag info`` would say, plus the transitions' episodes and actions."""
    from rosbags.highlevel import AnyReader

    if not (Path(bag) / "metadata.yaml").is_file():
        raise BagError(f"{bag}: no metadata.yaml (a killed recording? try `socialdqn bag-recover {bag}`)")
    lines = []
    with AnyReader([Path(bag)], default_typestore=typestore()) as reader:
        duration = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
        lines.append(f"bag {bag}: {reader.message_count} messages over {duration:.1f} s")
        for connection in sorted(reader.connections, key=lambda c: c.topic):
            lines.append(f"  {connection.topic:<36} {connection.msgtype:<34} {connection.msgcount}")
        actions: Counter[str] = Counter()
        episodes: set[tuple[str, int]] = set()
        returns = 0.0
        for connection, _, raw in reader.messages([c for c in reader.connections if c.topic == topics.TRANSITIONS]):
            message = reader.deserialize(raw, connection.msgtype)
            actions[message.action] += 1
            episodes.add((getattr(message, "run", ""), message.episode))
            returns += message.reward
        if actions:
            lines.append(f"transitions: {sum(actions.values())} in {len(episodes)} episodes, total reward "
                         f"{returns:+.2f}; actions {dict(actions)}")
    return "\n".join(lines)
