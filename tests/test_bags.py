"""Bags: Transition records round-trip, offline cross-checks drop inconsistent records, recovery."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from bagfactory import CLASSES, S, chain, image, step_record, write_bag
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from socialdqn_agent.offline import build_replay
from socialdqn_common import topics
from socialdqn_common.records import StateRecord
from socialdqn_common.reward import RewardTable
from socialdqn_data.bag import (
    BagError,
    BagWriter,
    bag_summary,
    find_mcap,
    message_definition,
    recover_bag,
    typestore,
)
from socialdqn_data.dataset import BagSource, load_steps
from socialdqn_msgs import msg as wire
from std_msgs.msg import String

ROOT = Path(__file__).resolve().parents[1]


def test_transitions_round_trip_through_both_readers(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", chain())
    assert (bag / "metadata.yaml").read_text().count("version: 9") == 1
    with AnyReader([bag], default_typestore=typestore()) as reader:
        messages = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                    if c.topic == topics.TRANSITIONS]
    assert [m.step for m in messages] == [1, 2, 3] and messages[0].action_index == 3
    assert list(messages[0].emotion_classes) == CLASSES and messages[1].state.stamps[0].sec == 12
    decoded = [m.ros_msg for m in read_ros2_messages(str(find_mcap(bag))) if m.channel.topic == topics.TRANSITIONS]
    assert decoded[2].next_state.labels == ["happiness"] * 8 and decoded[0].action_id == "b-1"
    assert "transitions: 3 in 1 episodes" in bag_summary(bag)


def test_a_bag_without_transitions_is_summarized_and_gives_no_steps(tmp_path: Path) -> None:
    """A camera-only recording (the agent never ran): rosbags, asked for no topic, reads them all, and the
    summary once decoded the images as transitions and failed."""
    writer = BagWriter(tmp_path / "camera")
    for second in range(3):
        writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", second * S, image(second * S, 5))
    writer.close()
    summary = bag_summary(tmp_path / "camera")
    assert summary.startswith(f"bag {tmp_path / 'camera'}: 3 messages") and "transitions:" not in summary
    steps, _, report = load_steps([tmp_path / "camera"], 4, RewardTable(), progress=False)
    assert (steps, report.records, report.sources[0].image_sizes) == ([], 0, {})


@pytest.mark.parametrize("json_records", [False, True], ids=["typed", "json-records"])
def test_consistent_bag_rebuilds_one_chain(tmp_path: Path, json_records: bool) -> None:
    bag = write_bag(tmp_path / "bag", chain(), json_records=json_records)
    steps, frames, report = load_steps([bag], 4, RewardTable(), progress=False)
    assert report.used == 3 and not report.dropped and report.reward_differs == 0
    replay, chains = build_replay(steps, frames, 4)
    assert chains == 1 and len(replay) == 3
    batch = replay.sample(3)
    assert batch.frames.shape == (3, 8, 198, 198) and np.allclose(batch.reward, -0.2)


@pytest.mark.parametrize(("records", "skip", "statuses", "reason"), [
    ([step_record(1, 1, 0, state=StateRecord([k * S for k in range(8)], ["sadness"] * 8, 3))], set(), None,
     "labels disagree with frame signals"),
    ([step_record(1, 1, 0, state=StateRecord([k * S for k in range(8)], ["happiness"] * 8, 1))], set(), None,
     "emotion is not the labels' majority"),
    ([step_record(1, 1, 0)], {3 * S}, None, "camera frame missing"),
    ([step_record(1, 1, 0)], set(), {"b-1": True}, "events disagree with the action status"),
    ([step_record(1, 1, 0, hand_touch=True)], set(), None, "done flags disagree with the events"),
    ([step_record(1, 1, 0, emotion_classes=["no_face", "face"], state=StateRecord([k * S for k in range(8)],
                                                                                    ["happiness"] * 8, 1),
                  next_state=StateRecord([(12 + k) * S for k in range(8)], ["happiness"] * 8, 1))],
     set(), None, "emotion classes differ from the config"),
])
@pytest.mark.parametrize("json_records", [False, True], ids=["typed", "json-records"])
def test_inconsistent_records_are_dropped_with_the_reason(tmp_path: Path, records, skip, statuses, reason,
                                                          json_records: bool) -> None:
    """Typed bags and bags of recorders from before the typed topics (JSON records) are checked alike."""
    good = step_record(2, 1, 100, action_id="g-1")
    bag = write_bag(tmp_path / "bag", [*records, good], skip, statuses, json_records=json_records)
    steps, _, report = load_steps([bag], 4, RewardTable(), progress=False)
    assert report.dropped == {reason: 1} and [s.episode for s in steps] == [2]


@pytest.mark.parametrize("json_records", [False, True], ids=["typed", "json-records"])
def test_signals_the_recorder_missed_are_told_apart_from_contradicting_ones(tmp_path: Path,
                                                                          json_records: bool) -> None:
    """A labelled frame without recorded signals cannot be confirmed; a frame the agent left
    unlabelled needs none; a contradiction, or any other inconsistency, is reported before a gap."""
    half_seen = StateRecord([(100 + k) * S for k in range(8)], ["happiness"] * 7 + [""], 2)
    contradicted = StateRecord([(200 + k) * S for k in range(8)], ["sadness"] * 8, 3)
    records = [step_record(1, 1, 0), step_record(2, 1, 100, state=half_seen, action_id="g-1"),
               step_record(3, 1, 200, state=contradicted, action_id="c-1"),
               step_record(4, 1, 300, action_id="e-1")]
    bag = write_bag(tmp_path / "bag", records, statuses={"e-1": True}, json_records=json_records,
                    skip_signals={3 * S, 107 * S, 201 * S, 303 * S})
    steps, _, report = load_steps([bag], 4, RewardTable(), progress=False)
    assert report.dropped == {"frame signals missing": 1, "labels disagree with frame signals": 1,
                              "events disagree with the action status": 1}
    assert [s.episode for s in steps] == [2]


def test_reward_is_recomputed_with_the_training_table(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", chain(steps=2))
    steps, _, report = load_steps([bag], 4, RewardTable(hs_fail=-0.5), progress=False)
    assert [s.reward for s in steps] == [-0.5, -0.5] and report.reward_differs == 2


def test_a_bag_without_metadata_is_refused_with_the_recovery_hint(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", chain())
    (bag / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="bag-recover"):
        load_steps([bag], 4, RewardTable(), progress=False)


def test_a_torn_recording_is_recovered_up_to_its_last_chunk(tmp_path: Path) -> None:
    """What a SIGKILL leaves: flushed chunks, a torn one, no summary and no metadata.yaml."""
    bag = tmp_path / "killed"
    writer = BagWriter(bag)
    for k in range(40):
        writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", k * S, image(k * S, k))
        writer.write_raw(topics.ACTION, "std_msgs/msg/String", k * S, serialize_message(String(data="wait")))
        if k % 10 == 9:
            writer.flush()
    writer.close()
    source = find_mcap(bag)
    data = source.read_bytes()
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / source.name).write_bytes(data[: len(data) // 2])  # the tail (and summary) lost
    output, counts = recover_bag(torn)
    assert 10 <= counts[topics.ACTION] < 40 and counts[topics.CAMERA] == counts[topics.ACTION]
    with AnyReader([output], default_typestore=typestore()) as reader:
        assert {c.topic: c.msgcount for c in reader.connections}[topics.ACTION] == counts[topics.ACTION]
    with pytest.raises(BagError, match="exists"):
        recover_bag(torn)
    shutil.rmtree(output)


def test_a_damaged_bag_is_a_bag_error_that_names_it(tmp_path: Path) -> None:
    """A copy cut short, one missing only its last bytes (the footer), one whose chunk does not decompress:
    rosbags' and zstd's errors, which the CLI cannot show as one line, become a BagError naming the bag
    (one of several) with the recovery hint."""
    good = write_bag(tmp_path / "good", chain())
    damaged = []
    for name, keep in (("half", lambda n: n // 2), ("footer", lambda n: n - 100)):
        bag = write_bag(tmp_path / name, chain(steps=5))
        data = find_mcap(bag).read_bytes()
        find_mcap(bag).write_bytes(data[: keep(len(data))])
        damaged.append(bag)
    garbled = write_bag(tmp_path / "garbled", chain(steps=5))  # whole, but a chunk's zstd frame overwritten
    data = bytearray(find_mcap(garbled).read_bytes())
    frame = data.index(b"\x28\xb5\x2f\xfd")  # the first zstd frame's magic
    data[frame + 4:frame + 36] = bytes(range(32))
    find_mcap(garbled).write_bytes(bytes(data))
    for bag in (*damaged, garbled):
        with pytest.raises(BagError, match=rf"^{bag}: .*bag-recover {bag}"):
            load_steps([good, bag], 4, RewardTable(), progress=False)
    for bag in damaged:  # bag-info reads the transitions' chunks only, which the garbled one's are not
        with pytest.raises(BagError, match=rf"^{bag}: .*bag-recover"):
            bag_summary(bag)


@pytest.mark.parametrize("tail", ["zeros", "garbage"])
def test_recovery_of_a_tail_chunk_filled_with_zeros_or_garbage(tmp_path: Path, tail: str) -> None:
    """A power loss can leave a torn chunk's bytes as zeros (or junk): its length field is then satisfied
    and the decompressor fails, which is the torn tail like any other."""
    bag = tmp_path / "killed"
    writer = BagWriter(bag)
    sizes = []
    for k in range(40):  # four chunks of ten frames, each flushed; then killed (no close)
        writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", k * S, image(k * S, k))
        if k % 10 == 9:
            writer.flush()
            sizes.append(find_mcap(bag).stat().st_size)
    data = bytearray(find_mcap(bag).read_bytes())
    middle = (sizes[2] + sizes[3]) // 2  # inside the fourth chunk
    rng = np.random.default_rng(0)
    data[middle:] = bytes(len(data) - middle) if tail == "zeros" else rng.bytes(len(data) - middle)
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / find_mcap(bag).name).write_bytes(bytes(data))
    output, counts = recover_bag(torn)
    assert counts[topics.CAMERA] == 30  # the three whole chunks
    with AnyReader([output], default_typestore=typestore()) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {topics.CAMERA: counts[topics.CAMERA]}


def test_a_recovery_that_fails_leaves_no_bag_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A write error (a full disk) is not a torn tail: it is raised, and no complete-looking half copy
    stays to block the retry."""
    bag = write_bag(tmp_path / "bag", chain())
    (bag / "metadata.yaml").unlink()

    def full_disk(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(BagWriter, "write_raw", full_disk)
    with pytest.raises(OSError, match="No space"):
        recover_bag(bag)
    assert not (tmp_path / "bag-recovered").exists()


def test_every_flush_reaches_the_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """flush (the recorder's, once a second) and close sync the .mcap: metadata.yaml, synced too, must
    never describe a file a power cut can still tear."""
    synced: list[int] = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real_fsync(fd))
    writer = BagWriter(tmp_path / "bag")
    writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", 0, image(0, 1))
    writer.flush()  # synced on a thread of its own, so the recorder's callbacks are not held up
    mcap_fd = writer._stream.fileno()
    deadline = time.monotonic() + 5
    while not synced and time.monotonic() < deadline:
        time.sleep(0.01)
    assert synced == [mcap_fd]
    writer.close()
    assert synced[:2] == [mcap_fd, mcap_fd] and len(synced) == 3  # then metadata.yaml's


def test_a_transition_in_two_bags_is_used_once(tmp_path: Path) -> None:
    """The same bag given twice, or a bag beside its bag-recover copy: its steps must not weigh double."""
    bag = write_bag(tmp_path / "bag", chain(steps=3))
    copy = tmp_path / "bag-recovered"
    shutil.copytree(bag, copy)
    other = write_bag(tmp_path / "other", chain(episode=2, steps=2))
    steps, _, report = load_steps([bag, copy, bag, other], 4, RewardTable(), progress=False)
    assert [(Path(s.bag).name, s.episode, s.step) for s in steps] == [
        ("bag", 1, 1), ("bag", 1, 2), ("bag", 1, 3), ("other", 2, 1), ("other", 2, 2)]
    assert (report.records, report.used, dict(report.dropped)) == (11, 5, {
        "the same transition in an earlier bag (or given twice)": 6})


def test_bags_are_never_overwritten(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", chain(steps=1))
    with pytest.raises(BagError, match="never overwritten"):
        BagWriter(tmp_path / "bag")


def test_frames_in_the_dataset_are_the_network_frames(tmp_path: Path) -> None:
    steps, frames, _ = load_steps([write_bag(tmp_path / "bag", chain(steps=1))], 4, RewardTable(), progress=False)
    frame = frames[steps[0].state[3]]
    assert frame.shape == (198, 198) and frame.dtype == np.uint8 and int(frame[0, 0]) == 3


def test_each_bag_says_whether_the_simulator_drew_its_frames_and_in_which_style(tmp_path: Path) -> None:
    simulated = write_bag(tmp_path / "sim", chain(), truth_style="heldout")
    robot = write_bag(tmp_path / "robot", chain(), image_size=(640, 480))
    _, _, report = load_steps([simulated, robot], 4, RewardTable(), progress=False)
    # chain(): three steps whose 8-frame states start 12 s apart, so 4 x 8 distinct frames
    assert report.sources == [BagSource(str(simulated), "simulator", {"heldout": 32}, {"distance": 32},
                                        {"320x240": 32}, 1.0, 3),
                              BagSource(str(robot), "unknown", {}, {}, {"640x480": 32}, 1.0, 3)]
    assert report.summary().endswith("; sim: the simulator (style heldout, face labels distance, images 320x240); "
                                     "robot: no simulator ground truth (a robot's camera?, images 640x480)")
    assert report.to_dict()["sources"][1] == {"bag": str(robot), "world": "unknown", "camera_styles": {},
                                              "face_labels": {}, "image_sizes": {"640x480": 32},
                                              "frame_interval_s": 1.0, "steps": 3}


def test_a_bags_image_sizes_count_the_frames_of_the_steps_it_gives(tmp_path: Path) -> None:
    """chain(steps=2): states at 0-7 s, 12-19 s, 24-31 s. Without the image at 27 s the second step is
    dropped, so the sizes count the first step's 16 frames, not the 23 images read for both."""
    bag = write_bag(tmp_path / "bag", chain(steps=2), skip_frames={27 * S})
    steps, _, report = load_steps([bag], 4, RewardTable(), progress=False)
    assert [s.step for s in steps] == [1] and report.dropped == {"camera frame missing": 1}
    assert report.sources[0].image_sizes == {"320x240": 16}
    # a bag without the camera topic: its steps are dropped for their missing frames (rosbags, asked for no
    # topic, reads them all: the loader once decoded the frame signals as images and failed), no size counted
    none = write_bag(tmp_path / "none", chain(steps=2), skip_frames={k * S for k in range(32)})
    steps, _, report = load_steps([none], 4, RewardTable(), progress=False)
    assert steps == [] and report.dropped == {"camera frame missing": 2} and report.sources[0].image_sizes == {}


# the ground truth's definition before camera_style and face_labels (2026-12-18), as bags of then hold it
OLD_GROUND_TRUTH = """std_msgs/Header header
string face
bool mutual_gaze
bool engaged
string human_id
string group
float32 distance_m
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def test_a_ground_truth_of_the_older_definition_is_the_simulators_in_an_unrecorded_style(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", chain(steps=1))  # 16 frames
    recovered = tmp_path / "old"
    writer = BagWriter(recovered)
    msgtype = "socialdqn_msgs/msg/GroundTruth"
    writer.add_topic(topics.SIM_GROUND_TRUTH, msgtype, definition=OLD_GROUND_TRUTH)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(OLD_GROUND_TRUTH, msgtype))
    types = store.types
    with AnyReader([bag], default_typestore=typestore()) as reader:  # the bag's own messages, as recorded
        for connection, stamp, raw in reader.messages():
            writer.write_raw(connection.topic, connection.msgtype, stamp, raw)
            if connection.topic == topics.CAMERA:
                sec, nanosec = divmod(stamp, S)
                header = types["std_msgs/msg/Header"](types["builtin_interfaces/msg/Time"](sec, nanosec), "")
                old = types[msgtype](header, "happiness", False, True, "f1", "positive", 2.0)
                writer.write_raw(topics.SIM_GROUND_TRUTH, msgtype, stamp, store.serialize_cdr(old, msgtype))
    writer.close()
    steps, _, report = load_steps([recovered], 4, RewardTable(), progress=False)
    assert len(steps) == 1
    assert report.sources == [BagSource(str(recovered), "simulator", {"unrecorded": 16}, {"unrecorded": 16},
                                        {"320x240": 16}, 1.0, 1)]


def test_a_ground_truth_the_record_refuses_still_marks_the_bag_as_the_simulators(tmp_path: Path) -> None:
    """A labelling rule this code does not know (a newer simulator's) is counted as invalid, not dropped:
    the frames are the simulator's all the same."""
    writer = BagWriter(tmp_path / "bag")
    for stamp in (1 * S, 2 * S, 3 * S):
        truth = wire.GroundTruth(face="no_face", human_id="f1", group="neutral", camera_style="flat",
                                 face_labels="newer" if stamp == 2 * S else "recall")
        truth.header.stamp.sec = stamp // S
        writer.write_raw(topics.SIM_GROUND_TRUTH, "socialdqn_msgs/msg/GroundTruth", stamp, serialize_message(truth))
    writer.close()
    _, _, report = load_steps([tmp_path / "bag"], 4, RewardTable(), progress=False)
    assert report.sources == [BagSource(str(tmp_path / "bag"), "simulator", {"flat": 2, "invalid": 1},
                                        {"recall": 2, "invalid": 1})]


def test_a_frame_the_agent_had_no_signals_for_is_accepted(tmp_path: Path) -> None:
    """The agent records the empty label when a frame's signals never reached it; that is no conflict."""
    labels = [""] + ["happiness"] * 7
    record = step_record(1, 1, 0, state=StateRecord([k * S for k in range(8)], labels, 2))
    steps, _, report = load_steps([write_bag(tmp_path / "bag", [record])], 4, RewardTable(), progress=False)
    assert report.used == 1 and steps[0].state_labels == labels


QOS = {"history": "keep_last", "depth": 20, "reliability": "best_effort", "durability": "volatile",
       "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 9223372036, "nsec": 854775807},
       "liveliness": "automatic", "liveliness_lease_duration": {"sec": 1, "nsec": 500},
       "avoid_ros_namespace_conventions": False}


def shipped_hash(msgtype: str) -> str:
    """The RIHS01 hash in the type description the installed message package ships."""
    package, _, name = msgtype.split("/")
    description = json.loads((Path(sys.prefix) / "share" / package / "msg" / f"{name}.json").read_text())
    return next(h["hash_string"] for h in description["type_hashes"] if h["type_name"] == msgtype)


def test_metadata_is_written_as_rosbag2_on_jazzy_writes_it(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic(topics.CAMERA, "sensor_msgs/msg/Image", [QOS])
    writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", 7 * S, image(7 * S, 1))
    writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", 5 * S, image(5 * S, 2))
    writer.write_raw(topics.ACTION, "std_msgs/msg/String", 9 * S + 4, serialize_message(String(data="wait")))
    writer.close()
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["version"], info["storage_identifier"], info["ros_distro"]) == (9, "mcap", "jazzy")
    assert info["starting_time"] == {"nanoseconds_since_epoch": 5 * S} and info["duration"] == {
        "nanoseconds": 4 * S + 4}
    assert info["message_count"] == 3 and info["relative_file_paths"] == ["bag_0.mcap"]
    assert info["files"] == [{"path": "bag_0.mcap", "starting_time": {"nanoseconds_since_epoch": 5 * S},
                              "duration": {"nanoseconds": 4 * S + 4}, "message_count": 3}]
    camera, action = info["topics_with_message_count"]
    assert camera == {"topic_metadata": {"name": topics.CAMERA, "type": "sensor_msgs/msg/Image",
                                         "serialization_format": "cdr", "offered_qos_profiles": [QOS],
                                         "type_description_hash": shipped_hash("sensor_msgs/msg/Image")},
                      "message_count": 2}
    assert action["topic_metadata"]["offered_qos_profiles"] == [] and action["message_count"] == 1
    with open(find_mcap(tmp_path / "bag"), "rb") as handle:
        mcap = make_reader(handle)
        channels = {c.topic: c.metadata for c in mcap.get_summary().channels.values()}
        embedded = {m.name: m.metadata for m in mcap.iter_metadata()}
    assert yaml.safe_load(channels[topics.CAMERA]["offered_qos_profiles"]) == [QOS]
    assert channels[topics.ACTION]["topic_type_hash"] == shipped_hash("std_msgs/msg/String")
    assert yaml.safe_load(embedded["rosbag2"]["serialized_metadata"]) == info
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        offered = next(c for c in reader.connections if c.topic == topics.CAMERA).ext.offered_qos_profiles
    assert offered[0].reliability == QosReliability.BEST_EFFORT and offered[0].depth == 20


def test_recovery_keeps_what_the_publishers_offered(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "killed")
    writer.add_topic(topics.ACTION, "std_msgs/msg/String", [QOS])
    for k in range(3):
        writer.write_raw(topics.ACTION, "std_msgs/msg/String", k * S, serialize_message(String(data=f"a{k}")))
    writer.flush()  # then SIGKILL: no summary, no metadata.yaml
    output, counts = recover_bag(tmp_path / "killed")
    assert counts[topics.ACTION] == 3
    info = yaml.safe_load((output / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"] == [QOS]


def test_a_type_the_bag_cannot_describe_is_refused_by_name() -> None:
    with pytest.raises(BagError, match="my_msgs/msg/Thing: not a ROS 2 Jazzy, socialdqn_msgs or hri_msgs type"):
        message_definition("my_msgs/msg/Thing")


FIELD_TYPE_IDS = {"int8": 2, "uint8": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7, "int64": 8, "uint64": 9,
                  "float32": 10, "float64": 11, "char": 13, "bool": 15, "byte": 16, "string": 17}  # rosidl FieldType
NESTED_TYPE, UNBOUNDED_SEQUENCE = 1, 144  # a nested type's id, and what a trailing [] adds to an id


def rihs01(description: dict) -> str:
    """REP-2011's RIHS01: sha256 of the type description as one-line JSON, default values left out."""
    def hashable(entry: dict) -> dict:
        return {"type_name": entry["type_name"],
                "fields": [{"name": f["name"], "type": f["type"]} for f in entry["fields"]]}

    text = json.dumps({"type_description": hashable(description["type_description"]),
                       "referenced_type_descriptions": [hashable(e) for e in
                                                        description["referenced_type_descriptions"]]},
                      separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


def msg_description(name: str) -> dict:
    """A msg_defs/ type's description, from its .msg file."""
    fields = []
    for line in (ROOT / "msg_defs" / "socialdqn_msgs" / "msg" / f"{name}.msg").read_text().splitlines():
        if not (line := line.split("#")[0].strip()):
            continue
        field_type, field_name = line.split()
        base = field_type.removesuffix("[]")
        nested = "" if base in FIELD_TYPE_IDS else (base.replace("/", "/msg/") if "/" in base
                                                     else f"socialdqn_msgs/msg/{base}")
        type_id = FIELD_TYPE_IDS.get(base, NESTED_TYPE) + (UNBOUNDED_SEQUENCE if field_type.endswith("[]") else 0)
        fields.append({"name": field_name, "type": {"type_id": type_id, "capacity": 0, "string_capacity": 0,
                                                    "nested_type_name": nested}})
    return {"type_name": f"socialdqn_msgs/msg/{name}", "fields": fields}


def test_the_bag_only_types_hash_is_their_rihs01(tmp_path: Path) -> None:
    shipped = json.loads((Path(sys.prefix) / "share/sensor_msgs/msg/Image.json").read_text())
    assert rihs01(shipped["type_description_msg"]) == shipped_hash("sensor_msgs/msg/Image")  # the method holds
    time = json.loads((Path(sys.prefix) / "share/builtin_interfaces/msg/Time.json").read_text())
    transition = {"type_description": msg_description("Transition"),
                  "referenced_type_descriptions": [time["type_description_msg"]["type_description"],
                                                   msg_description("StateRef")]}  # sorted by type name
    bag = write_bag(tmp_path / "bag", chain(steps=1))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
              for t in info["topics_with_message_count"]}
    assert hashes[topics.TRANSITIONS] == rihs01(transition)
