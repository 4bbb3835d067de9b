"""The rosidl interface packages built from msg_defs/ by ``make install`` (tools/build-interfaces.sh).

The hri_msgs subset must be wire- and hash-identical to ROS4HRI's, so that our perception can run
beside or instead of a ROS4HRI stack: its RIHS01 hashes are compared with values computed from the
upstream definitions (ros4hri/hri_msgs, ROS 2 branch ``humble-devel`` at 4e7c176, release 2.0.0).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROOT = Path(__file__).resolve().parents[1]
MSG_DEFS = ROOT / "msg_defs"
SHARE = Path(sys.prefix) / "share"

# RIHS01 of ROS4HRI's own definitions, computed from the upstream .msg files.
ROS4HRI_HASHES = {
    "hri_msgs/msg/EngagementLevel": "RIHS01_275391f46d2e6cc0d21085f8e02dce6a8150baa57539ec99bd9f4e0321443788",
    "hri_msgs/msg/Expression": "RIHS01_411b88e0604397d44775d8ec6a4bc69398fb0dfbfe864c33a40fa99ee85f1b00",
    "hri_msgs/msg/Gaze": "RIHS01_e8c46fafadbeca4367ca1987944b54863fcfc0175319002a76df5298570f4ab3",
    "hri_msgs/msg/IdsList": "RIHS01_7e0812d1ac945c98fd3e393568d581ad0ab567f37b24eff633eab778c1bfe62d",
}
# ROS4HRI's Expression constants, in its order (names and values are part of the contract).
ROS4HRI_EXPRESSIONS = [
    "neutral", "angry", "sad", "happy", "surprised", "disgusted", "scared", "pleading", "vulnerable",
    "despaired", "guilty", "disappointed", "embarrassed", "horrified", "skeptical", "annoyed", "furious",
    "suspicious", "rejected", "bored", "tired", "asleep", "confused", "amazed", "excited"]


def definitions(package: str) -> dict[str, str]:
    return {f"{package}/msg/{path.stem}": path.read_text()
            for path in sorted((MSG_DEFS / package / "msg").glob("*.msg"))}


def rosbags_hashes(package: str) -> dict[str, str]:
    """RIHS01 of msg_defs/<package> by rosbags' implementation, independent of rosidl's."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in definitions(package).items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return {name: store.hash_rihs01(name) for name in types}


def installed_hash(type_name: str) -> str:
    """The hash rosidl generated for the installed package (what rclpy and rosbag2 announce)."""
    description = json.loads((SHARE / f"{type_name}.json").read_text())
    (entry,) = [h for h in description["type_hashes"] if h["type_name"] == type_name]
    return entry["hash_string"]


def test_our_hri_msgs_definitions_hash_as_ros4hri_s() -> None:
    assert rosbags_hashes("hri_msgs") == ROS4HRI_HASHES


@pytest.mark.parametrize("type_name", sorted(ROS4HRI_HASHES))
def test_the_built_hri_msgs_announce_ros4hri_s_hashes(type_name: str) -> None:
    assert installed_hash(type_name) == ROS4HRI_HASHES[type_name]


def test_the_built_socialdqn_msgs_hash_as_their_definitions() -> None:
    expected = rosbags_hashes("socialdqn_msgs")
    assert expected  # every definition of msg_defs/socialdqn_msgs is built
    assert {name: installed_hash(name) for name in expected} == expected


def test_expression_keeps_ros4hri_s_constants() -> None:
    from hri_msgs.msg import EngagementLevel, Expression

    constants = [line.split("=")[1].strip('"') for line in definitions("hri_msgs")["hri_msgs/msg/Expression"]
                 .splitlines() if line.startswith("string ") and "=" in line]
    assert constants == ROS4HRI_EXPRESSIONS
    assert Expression.HAPPY == "happy" and Expression.SCARED == "scared"
    assert (EngagementLevel.UNKNOWN, EngagementLevel.ENGAGED, EngagementLevel.DISENGAGING) == (0, 3, 4)


def test_rclpy_bytes_decode_in_rosbags_and_back() -> None:
    """The wire format: rclpy's CDR of a built message is what rosbags (another implementation) reads."""
    from hri_msgs.msg import IdsList
    from socialdqn_msgs.msg import StateRef

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for package in ("hri_msgs", "socialdqn_msgs"):
        for name, text in definitions(package).items():
            types.update(get_types_from_msg(text, name))
    store.register(types)
    ids = IdsList(ids=["f0a1b2", "f0c3d4"])
    ids.header.stamp.sec, ids.header.frame_id = 12, "CameraTop_optical_frame"
    decoded = store.deserialize_cdr(bytes(serialize_message(ids)), "hri_msgs/msg/IdsList")
    assert (decoded.ids, decoded.header.stamp.sec, decoded.header.frame_id) == (
        ["f0a1b2", "f0c3d4"], 12, "CameraTop_optical_frame")
    ref = store.types["socialdqn_msgs/msg/StateRef"](
        stamps=[store.types["builtin_interfaces/msg/Time"](sec=3, nanosec=500)], labels=["happy"], emotion=2)
    back = deserialize_message(bytes(store.serialize_cdr(ref, "socialdqn_msgs/msg/StateRef")), StateRef)
    assert (back.stamps[0].sec, back.stamps[0].nanosec, back.labels, back.emotion) == (3, 500, ["happy"], 2)


def test_the_build_script_leaves_an_installed_hri_msgs_alone(tmp_path: Path) -> None:
    """On a robot with ROS4HRI's hri_msgs (another prefix on AMENT_PREFIX_PATH) ours is not built;
    the second run of the script is also the idempotence check: it rebuilds nothing."""
    other = tmp_path / "opt-ros"
    (other / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (other / "share/ament_index/resource_index/packages/hri_msgs").touch()
    env = {**os.environ, "AMENT_PREFIX_PATH": str(other)}
    result = subprocess.run([str(ROOT / "tools/build-interfaces.sh"), sys.prefix], env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "hri_msgs: using the installed ROS4HRI package" in result.stdout
    assert "socialdqn_msgs: built into" in result.stdout
