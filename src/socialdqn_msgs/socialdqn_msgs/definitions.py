"""The bag-only message definitions of ``msg_defs/`` (shipped in this package as ``msg/``).

They never travel on the wire (no rosidl build is needed); the recorder registers them with the
rosbags typestore and embeds them as ``ros2msg`` schemas in every bag.
"""

from __future__ import annotations

from importlib import resources

PACKAGE = "socialdqn_msgs"
MESSAGES = ("StateRef", "Transition")  # dependencies first


def type_name(message: str) -> str:
    return f"{PACKAGE}/msg/{message}"


def definition(message: str) -> str:
    return (resources.files(PACKAGE) / "msg" / f"{message}.msg").read_text()


def definitions() -> dict[str, str]:
    """``{"socialdqn_msgs/msg/StateRef": text, ...}`` in dependency order."""
    return {type_name(message): definition(message) for message in MESSAGES}
