"""A recorder started seconds after the agent has published still records the agent's first outputs,
and writes each topic's offered QoS and type hash where ``ros2 bag play`` and rosbag2's MCAP plugin
read them."""

from __future__ import annotations

import json
import os
import struct
import sys
import time
from collections import Counter
from pathlib import Path

import yaml
from graph import NodeProcess, ros_env, wait_for
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from publish_agent_outputs import COUNT, outputs
from rosbags.highlevel import AnyReader
from socialdqn_common import topics
from socialdqn_data.bag import find_mcap, typestore

HERE = Path(__file__).resolve().parent
INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE: 2**63 - 1 ns
# what agent_output() offers, as DDS discovery reports a remote publisher: its history and depth are
# no part of the discovery data, so they arrive as unknown and 0 (ros2 bag record records the same)
OFFERED = {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "transient_local",
           "deadline": INFINITE, "lifespan": INFINITE, "liveliness": "automatic",
           "liveliness_lease_duration": INFINITE, "avoid_ros_namespace_conventions": False}
TYPES = {topics.ACTION: "socialdqn_msgs/msg/ActionCommand", topics.EPISODE: "socialdqn_msgs/msg/EpisodeRequest",
         topics.STEP: "socialdqn_msgs/msg/Transition", topics.Q_VALUES: "std_msgs/msg/Float32MultiArray"}


def shipped_hash(msgtype: str) -> str:
    """The RIHS01 hash the installed message package ships in its type description."""
    package, _, name = msgtype.split("/")
    description = json.loads((Path(sys.prefix) / "share" / package / "msg" / f"{name}.json").read_text())
    return next(h["hash_string"] for h in description["type_hashes"] if h["type_name"] == msgtype)


def recorded_so_far(bag: Path) -> Counter[str]:
    """Messages per topic in the flushed part of a recording still being written."""
    counts: Counter[str] = Counter()
    channels: dict[int, str] = {}
    files = list(bag.glob("*.mcap"))
    if not files:
        return counts
    with open(files[0], "rb") as handle:
        try:
            for record in StreamReader(handle, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    counts[channels[record.channel_id]] += 1
        except (McapError, EOFError, ValueError, struct.error):
            pass  # the chunk being written
    return counts


def test_a_late_recorder_gets_the_agents_first_outputs_and_their_qos(tmp_path: Path) -> None:
    env = ros_env(int(os.environ["ROS_DOMAIN_ID"]), tmp_path)
    agent = NodeProcess("agent_outputs", [sys.executable, str(HERE / "publish_agent_outputs.py")], env, tmp_path)
    recorder = None
    try:
        started = time.monotonic()
        wait_for(lambda: "published" in agent.text(), 30, "the outputs to be published")
        time.sleep(max(0.0, started + 3.0 - time.monotonic()))  # the recorder starts ~3 s after the agent
        bag = tmp_path / "late"
        recorder = NodeProcess("recorder", [str(Path(sys.executable).parent / "socialdqn_recorder"), "--ros-args",
                                            "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=late",
                                            "-p", "flush_every_s:=0.2"], env, tmp_path)
        wait_for(lambda: all(recorded_so_far(bag)[t] == COUNT for t in (*TYPES, topics.TRANSITIONS)), 30,
                 f"the recorder to write the {COUNT} messages of each agent output")
        assert recorder.stop() == 0, recorder.text()
    finally:
        if recorder is not None:
            recorder.stop()
        agent.stop()

    published = outputs()
    with AnyReader([bag], default_typestore=typestore()) as reader:
        got: dict[str, list] = {}
        for connection, _, raw in reader.messages():
            got.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    assert [m.id for m in got[topics.ACTION]] == [m.id for m in published[topics.ACTION]] == ["late-1", "late-2",
                                                                                              "late-3"]
    assert [m.request for m in got[topics.EPISODE]] == ["late:1", "late:2", "late:3"]
    assert [m.step for m in got[topics.STEP]] == [1, 2, 3]
    assert [list(m.data) for m in got[topics.Q_VALUES]] == [[0, 0.25, 0.5, 0], [1, 1.25, 1.5, -1], [2, 2.25, 2.5, -2]]
    assert [m.step for m in got[topics.TRANSITIONS]] == [1, 2, 3]

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["version"], info["ros_distro"], info["storage_identifier"]) == (9, "jazzy", "mcap")
    described = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    with open(find_mcap(bag), "rb") as handle:
        mcap = make_reader(handle)
        channels = {c.topic: c.metadata for c in mcap.get_summary().channels.values()}
        embedded = {m.name: m.metadata for m in mcap.iter_metadata()}
    for topic, msgtype in TYPES.items():
        assert described[topic]["type"] == msgtype
        assert described[topic]["offered_qos_profiles"] == [OFFERED], topic
        assert described[topic]["type_description_hash"] == shipped_hash(msgtype), topic
        assert yaml.safe_load(channels[topic]["offered_qos_profiles"]) == [OFFERED], topic
        assert channels[topic]["topic_type_hash"] == shipped_hash(msgtype), topic
    assert yaml.safe_load(embedded["rosbag2"]["serialized_metadata"]) == info


def test_what_reached_the_recorder_before_ctrl_c_is_in_the_bag(tmp_path: Path) -> None:
    """A burst published just before the recorder is stopped (the agent's last step, the last frames'
    signals): the spin loop took one queued message per turn and dropped the rest at the stop."""
    from rclpy.qos import QoSProfile
    from ros_probe import RosProbe
    from socialdqn_common.messages import to_message
    from socialdqn_common.records import FrameSignals
    from socialdqn_msgs import msg as wire

    domain = int(os.environ["ROS_DOMAIN_ID"])
    recorder = NodeProcess("recorder", [str(Path(sys.executable).parent / "socialdqn_recorder"), "--ros-args",
                                        "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=burst"],
                           ros_env(domain, tmp_path), tmp_path)
    probe = RosProbe("burst_test", domain)
    try:
        publisher = probe.node.create_publisher(wire.FrameSignals, topics.FRAME_SIGNALS, QoSProfile(depth=1000))
        probe.until(lambda: publisher.get_subscription_count() > 0, "the recorder's subscription")
        for k in range(300):
            publisher.publish(to_message(FrameSignals(stamp_ns=(k + 1) * 10**8)))
        time.sleep(0.2)  # delivered to the recorder's process, not yet taken by its callbacks
        assert recorder.stop() == 0, recorder.text()
    finally:
        recorder.stop()
        probe.close()
    with AnyReader([tmp_path / "burst"], default_typestore=typestore()) as reader:
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp.sec * 10**9
                  + reader.deserialize(raw, c.msgtype).header.stamp.nanosec
                  for c, _, raw in reader.messages() if c.topic == topics.FRAME_SIGNALS]
    assert stamps == [(k + 1) * 10**8 for k in range(300)]
