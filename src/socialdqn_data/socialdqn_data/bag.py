"""rosbag2 bags with MCAP storage, written as ``ros2 bag record`` on Jazzy writes them.

``metadata.yaml`` version 9 with ``ros_distro: jazzy``, each topic's offered QoS profiles and RIHS01
type hash; an MCAP file (zstd-compressed chunks) whose channels carry the ``offered_qos_profiles`` and
``topic_type_hash`` keys that rosbag2's MCAP plugin writes and reads back, and the same metadata in
its ``rosbag2`` metadata record. So ``ros2 bag info``/``play`` on a robot laptop read what was
offered (``play`` re-offers transient-local where it was recorded), and this machine reads the bags
with ``rosbags`` or ``mcap``. Written with the ``mcap`` library's public writer; also here: the
typestore with our bag-only types, the CDR encapsulations we decode, and recovery of killed recordings.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import struct
import threading
from collections import Counter
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from socialdqn_common import topics
from socialdqn_common.actions import ACTIONS
from socialdqn_common.definitions import definitions, type_name
from socialdqn_common.files import atomic_write_text
from socialdqn_common.records import StateRecord, StepRecord, split_ns, stamp_ns

TRANSITION_TYPE = type_name("Transition")
STATEREF_TYPE = type_name("StateRef")

# What the recorder subscribes to by default: topic -> ROS type.
RECORDED_TOPICS: dict[str, str] = {
    topics.CAMERA: "sensor_msgs/msg/Image",
    topics.SIM_GROUND_TRUTH: "socialdqn_msgs/msg/GroundTruth",
    topics.HAND_TOUCH: "std_msgs/msg/Bool",
    topics.LOOKING_AT_ROBOT: "std_msgs/msg/Bool",  # robot sessions (naoqi backend)
    topics.NAOQI_EXPRESSION: "socialdqn_msgs/msg/NaoqiExpression",  # robot sessions with face_characteristics
    topics.FRAME_SIGNALS: "socialdqn_msgs/msg/FrameSignals",
    topics.FACES_TRACKED: "hri_msgs/msg/IdsList",
    topics.GAZING: "hri_msgs/msg/Gaze",
    topics.ACTION: "socialdqn_msgs/msg/ActionCommand",
    topics.Q_VALUES: "std_msgs/msg/Float32MultiArray",
    topics.ACTION_STATUS: "socialdqn_msgs/msg/ActionStatus",
    topics.EPISODE: "socialdqn_msgs/msg/EpisodeRequest",
    topics.STEP: "socialdqn_msgs/msg/Transition",
}


class BagError(ValueError):
    """A bag that cannot be read or written as asked, with the reason."""


@cache
def typestore() -> Typestore:
    """ROS 2 Jazzy types plus ``socialdqn_msgs`` and the ``hri_msgs`` subset (from ``msg_defs/``)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for name, text in definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


# Every serialised message starts with a 4-byte encapsulation header (OMG DDS-XTypes 1.3, 7.6.3.1.2;
# the values of eProsima Fast CDR, the serialiser under ROS 2 Jazzy's Fast DDS): a big-endian 2-byte
# representation identifier, then 2 option bytes. ROS 2 messages are final types, so ROS 2 writes
# plain CDR (XCDR1, the default) or, with the XCDR2 data representation, plain CDR2; bit 0 is the
# byte order (1 = little endian).
CDR, XCDR2 = "CDR", "XCDR2"
ENCAPSULATIONS: dict[int, tuple[str, bool]] = {
    0x0000: (CDR, False), 0x0001: (CDR, True), 0x0006: (XCDR2, False), 0x0007: (XCDR2, True)}
_OTHER_ENCAPSULATIONS = {0x0002: "PL_CDR_BE", 0x0003: "PL_CDR_LE", 0x0004: "XML", 0x0008: "D_CDR2_BE",
                         0x0009: "D_CDR2_LE", 0x000A: "PL_CDR2_BE", 0x000B: "PL_CDR2_LE"}
_EIGHT_BYTE_TYPES = {"float64", "int64", "uint64"}


def encapsulation(raw: bytes | memoryview) -> tuple[str, bool]:
    """``(CDR or XCDR2, little endian)`` of a serialised message; a BagError names any other kind."""
    if len(raw) < 4:
        raise BagError(f"{len(raw)} bytes are no serialised message (its encapsulation header alone is 4)")
    kind = raw[0] << 8 | raw[1]
    if kind not in ENCAPSULATIONS:
        raise BagError(f"encapsulation 0x{kind:04x} ({_OTHER_ENCAPSULATIONS.get(kind, 'unknown')}) is not one "
                       f"ROS 2 writes: plain CDR or XCDR2, little or big endian")
    return ENCAPSULATIONS[kind]


def cdr_stamp_ns(raw: bytes | memoryview) -> int:
    """The header stamp of a serialised stamped message, read without deserialising it.

    After the 4-byte encapsulation header come header.stamp's int32 sec and uint32 nanosec, at the
    same offset in CDR and XCDR2, in the byte order the header names. Reading 431,000 camera images
    in full only to learn their stamps would take most of an offline run's loading time, and the
    recorder counts dropped camera frames from these stamps without decoding each image.
    """
    _, little = encapsulation(raw)
    return stamp_ns(*struct.unpack_from("<iI" if little else ">iI", raw, 4))


def _has_eight_byte_values(store: Typestore, msgtype: str) -> bool:
    def walk(desc: tuple[Any, Any]) -> bool:
        kind, arg = desc
        if kind == Nodetype.BASE:
            return arg[0] in _EIGHT_BYTE_TYPES
        if kind == Nodetype.NAME:
            return any(walk(field) for _, field in store.fielddefs[arg][1])
        return walk(arg[0])  # an array or sequence of its element type

    return any(walk(field) for _, field in store.fielddefs[msgtype][1])


def decode_cdr(store: Typestore, raw: bytes | memoryview, msgtype: str) -> Any:
    """A serialised message (CDR or XCDR2, either byte order) as an object of ``store``'s types.

    rosbags decodes CDR only. Plain XCDR2 differs from CDR only in aligning 8-byte values to 4
    instead of 8, so a type without them has the same bytes and is decoded as CDR; XCDR2 of a type
    with them is refused.
    """
    kind, little = encapsulation(raw)
    if kind == XCDR2:
        if _has_eight_byte_values(store, msgtype):
            raise BagError(f"{msgtype} in XCDR2 cannot be decoded: its 8-byte values are aligned differently "
                           f"from CDR, the only encoding rosbags decodes")
        raw = bytes((0, int(little))) + bytes(raw[2:])
    return store.deserialize_cdr(raw, msgtype)


def ros_message_class(msgtype: str) -> type:
    """``sensor_msgs/msg/Image`` -> the rclpy message class (no rosidl_runtime_py on this stack)."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


# What rosbag2 on Jazzy writes (rosbag2_storage's yaml.hpp and qos.cpp, rosbag2_storage_mcap).
BAG_VERSION = 9
ROS_DISTRO = "jazzy"
SERIALIZATION_FORMAT = "cdr"
CHUNK_SIZE = 1 << 20  # bytes of messages per MCAP chunk; flush() closes a smaller one


def offered_qos(profile: Any) -> dict[str, Any]:
    """One publisher's QoS (an rclpy ``QoSProfile``, as ``get_publishers_info_by_topic`` reports it) in
    the form rosbag2 writes from metadata version 9 on: policies by their rmw names, durations as
    ``sec``/``nsec``. Read by attribute, so this module needs no rclpy."""

    def duration(value: Any) -> dict[str, int]:
        sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
        return {"sec": sec, "nsec": nsec}

    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
            "deadline": duration(profile.deadline), "lifespan": duration(profile.lifespan),
            "liveliness": profile.liveliness.name.lower(),
            "liveliness_lease_duration": duration(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions)}


def message_definition(msgtype: str, definition: str | None = None) -> tuple[str, str]:
    """``(message definition, RIHS01 hash)`` of a type, from :func:`typestore` or from the ``definition``
    given (the schema of a bag being recovered); a BagError for a type neither describes."""
    try:
        if definition is None:
            store = typestore()
            definition, _ = store.generate_msgdef(msgtype, ros_version=2)
            return definition, store.hash_rihs01(msgtype)
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(definition, msgtype))
        return definition, store.hash_rihs01(msgtype)
    except Exception as error:  # noqa: BLE001 - rosbags raises several kinds for an unknown type
        raise BagError(f"{msgtype}: not a ROS 2 Jazzy, socialdqn_msgs or hri_msgs type ({error})") from error


class _PlainDumper(yaml.SafeDumper):
    """Writes a value shared between two places twice instead of as a YAML anchor and alias."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def _yaml(value: Any) -> str:
    return yaml.dump(value, Dumper=_PlainDumper, sort_keys=False)


@dataclass
class _Topic:
    channel_id: int
    msgtype: str
    offered_qos: list[dict[str, Any]]
    type_hash: str


class BagWriter:
    """One bag folder; a topic is added on first use unless :meth:`add_topic` named its offered QoS first.

    ``flush`` bounds what a SIGKILL loses; ``close`` writes the MCAP summary and ``metadata.yaml``.
    """

    def __init__(self, path: Path, compression: str = "zstd") -> None:
        if compression not in ("zstd", "none"):
            raise BagError(f"compression must be zstd or none, not {compression!r}")
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f"{self.path} exists; bags are never overwritten") from None
        self.store = typestore()
        self.file_name = f"{self.path.name}_0.mcap"  # as ros2 bag record names the first file
        self._syncing: threading.Thread | None = None  # the last flush's fsync
        self._stream = open(self.path / self.file_name, "xb")  # noqa: SIM115 - closed by close()
        # MCAP chunk compression, which every MCAP reader understands
        self._mcap = McapWriter(self._stream, chunk_size=CHUNK_SIZE,
                                compression=CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE)
        self._mcap.start(profile="ros2", library="socialdqn_data.bag")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self.counts: Counter[str] = Counter()
        self._first_ns: int | None = None
        self._last_ns = 0

    def add_topic(self, topic: str, msgtype: str, offered_qos_profiles: Sequence[dict[str, Any]] = (),
                  definition: str | None = None) -> None:
        """Register a topic with what its publishers offered (see :func:`offered_qos`), before its first
        message; ``definition`` replaces the typestore's (see :func:`message_definition`)."""
        if topic in self.topics:
            raise BagError(f"{topic} is already in {self.path}")
        msgdef, type_hash = message_definition(msgtype, definition)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, "ros2msg", msgdef.encode())
        profiles = [dict(p) for p in offered_qos_profiles]
        channel = self._mcap.register_channel(topic, SERIALIZATION_FORMAT, self._schemas[msgtype], {
            "offered_qos_profiles": _yaml(profiles), "topic_type_hash": type_hash})
        self.topics[topic] = _Topic(channel, msgtype, profiles, type_hash)

    def write_raw(self, topic: str, msgtype: str, t_ns: int, data: bytes | memoryview) -> None:
        if topic not in self.topics:
            self.add_topic(topic, msgtype)
        entry = self.topics[topic]
        if entry.msgtype != msgtype:
            raise BagError(f"{topic} is {entry.msgtype} in this bag, not {msgtype}")
        self._mcap.add_message(entry.channel_id, log_time=t_ns, data=bytes(data), publish_time=t_ns)
        self.counts[topic] += 1
        self._first_ns = t_ns if self._first_ns is None else min(self._first_ns, t_ns)
        self._last_ns = max(self._last_ns, t_ns)

    def write_message(self, topic: str, msgtype: str, t_ns: int, message: Any) -> None:
        self.write_raw(topic, msgtype, t_ns, self.store.serialize_cdr(message, msgtype))

    def flush(self) -> None:
        """Close the pending MCAP chunk and put it on disk, so a power cut keeps everything up to here.

        The sync runs on a thread of its own: on slow storage it can take a tenth of a second, which on the
        recorder's only callback thread would hold up the messages queued behind it. While one still runs,
        the next flush leaves its data to the sync after it (or to close's).
        """
        self._mcap.flush()
        self._stream.flush()
        if self._syncing is None or not self._syncing.is_alive():
            self._syncing = threading.Thread(target=os.fsync, args=(self._stream.fileno(),), name="bag-fsync",
                                             daemon=True)
            self._syncing.start()

    def metadata(self) -> dict[str, Any]:
        """The bag's ``rosbag2_bagfile_information``, as rosbag2 writes it (metadata version 9)."""
        start = self._first_ns or 0
        duration = {"nanoseconds": self._last_ns - start if self._first_ns is not None else 0}
        total = sum(self.counts.values())
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": duration,
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": name, "type": entry.msgtype,
                                    "serialization_format": SERIALIZATION_FORMAT,
                                    "offered_qos_profiles": entry.offered_qos,
                                    "type_description_hash": entry.type_hash},
                 "message_count": self.counts[name]}
                for name, entry in self.topics.items()],
            "compression_format": "",  # chunk compression is the MCAP file's own, not rosbag2's file/message mode
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": duration, "message_count": total}],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> None:
        info = self.metadata()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _yaml(info)})
        self._mcap.finish()
        self._stream.flush()
        if self._syncing is not None:
            self._syncing.join()
        os.fsync(self._stream.fileno())  # before metadata.yaml says the bag is complete
        self._stream.close()
        atomic_write_text(self.path / "metadata.yaml", _yaml({"rosbag2_bagfile_information": info}))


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
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    bag = Path(bag)
    source = find_mcap(bag)
    output = Path(output) if output else bag.with_name(bag.name + "-recovered")
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str]] = {}
    writer = BagWriter(output)
    try:
        with open(source, "rb") as handle:
            try:
                for record in StreamReader(handle, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        schema = schemas[record.schema_id]
                        channels[record.id] = (record.topic, schema.name)
                        if record.topic not in writer.topics:  # its recorded definition and offered QoS kept
                            offered = yaml.safe_load(record.metadata.get("offered_qos_profiles", "")) or []
                            writer.add_topic(record.topic, schema.name, offered, schema.data.decode())
                    elif isinstance(record, Message) and record.channel_id in channels:
                        topic, msgtype = channels[record.channel_id]
                        writer.write_raw(topic, msgtype, record.log_time, record.data)
            except (BagError, OSError):
                raise
            except Exception:  # noqa: BLE001 - any reader or decompressor error (McapError, struct.error,
                pass  # zstd's or lz4's, MemoryError from a garbage length) is the torn tail of a killed
                # recording, in a chunk or an index: everything before it is kept
    except BaseException:
        writer.close()
        shutil.rmtree(output, ignore_errors=True)  # never a complete-looking bag that blocks a retry
        raise
    writer.close()
    return output, writer.counts


def topic_messages(reader: Any, wanted: Collection[str]) -> Iterator[tuple[Any, bytes]]:
    """(connection, raw message) of the ``wanted`` topics in log order; none when the bag holds none of
    them (rosbags' ``messages`` reads every topic when given no connection)."""
    connections = [c for c in reader.connections if c.topic in wanted]
    if connections:
        for connection, _, raw in reader.messages(connections=connections):
            yield connection, raw


@contextlib.contextmanager
def open_bag(bag: Path, store: Typestore | None = None) -> Iterator[Any]:
    """rosbags' ``AnyReader`` on one bag; what goes wrong while reading it (a torn or damaged file, or a
    BagError of the caller's) is a BagError that names the bag, so a user of several bags sees which."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError

    try:
        with AnyReader([Path(bag)], default_typestore=store or typestore()) as reader:
            yield reader
    except BagError as error:
        raise BagError(f"{bag}: {error}") from error
    # rosbags' own errors, and its decompressors' on a damaged chunk: zstd's, and lz4's RuntimeError
    except (AnyReaderError, ReaderError, _zstd().ZstdError, RuntimeError) as error:
        raise BagError(f"{bag}: {error} (a damaged or torn recording? `socialdqn bag-recover {bag}` keeps what "
                       f"can be read)") from error


def _zstd() -> Any:
    """The zstd module rosbags decompresses chunks with (Python 3.14's, else its backport)."""
    try:
        from compression import zstd
    except ImportError:
        from backports import zstd
    return zstd


def bag_summary(bag: Path) -> str:
    """What ``ros2 bag info`` would say, plus the transitions' episodes and actions."""
    if not (Path(bag) / "metadata.yaml").is_file():
        raise BagError(f"{bag}: no metadata.yaml (a killed recording? try `socialdqn bag-recover {bag}`)")
    lines = []
    with open_bag(bag) as reader:
        duration = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
        lines.append(f"bag {bag}: {reader.message_count} messages over {duration:.1f} s")
        for connection in sorted(reader.connections, key=lambda c: c.topic):
            lines.append(f"  {connection.topic:<36} {connection.msgtype:<34} {connection.msgcount}")
        actions: Counter[str] = Counter()
        episodes: set[tuple[str, int]] = set()
        returns = 0.0
        for connection, raw in topic_messages(reader, (topics.TRANSITIONS,)):
            message = decode_cdr(reader.typestore, raw, connection.msgtype)
            actions[message.action] += 1
            episodes.add((getattr(message, "run", ""), message.episode))
            returns += message.reward
        if actions:
            lines.append(f"transitions: {sum(actions.values())} in {len(episodes)} episodes, total reward "
                         f"{returns:+.2f}; actions {dict(actions)}")
    return "\n".join(lines)
