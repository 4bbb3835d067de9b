"""The ``socialdqn_msgs`` message definitions of ``msg_defs/socialdqn_msgs/msg/`` (shipped here as ``msg/``).

The recorder registers them with the rosbags typestore and embeds them as ``ros2msg`` schemas in
every bag, so a bag decodes where the interface package is not installed.
"""

from __future__ import annotations

from importlib import resources

PACKAGE = "socialdqn_msgs"  # the interface package that owns the types
MESSAGES = ("StateRef", "Transition")  # dependencies first


def type_name(message: str) -> str:
    return f"{PACKAGE}/msg/{message}"


def definition(message: str) -> str:
    return (resources.files(__package__) / "msg" / f"{message}.msg").read_text()


def definitions() -> dict[str, str]:
    """``{"socialdqn_msgs/msg/StateRef": text, ...}`` in dependency order."""
    return {type_name(message): definition(message) for message in MESSAGES}
