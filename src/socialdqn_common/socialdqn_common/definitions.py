"""The message definitions of the interface packages in ``msg_defs/`` (shipped here as ``interfaces/``).

The recorder registers them with the rosbags typestore and embeds them as ``ros2msg`` schemas in
every bag, so a bag decodes where the interface packages are not installed.
"""

from __future__ import annotations

from importlib import resources

PACKAGE = "socialdqn_msgs"  # the interface package that owns the project's types
MESSAGES = ("StateRef", "Transition", "GroundTruth", "FrameSignals", "RobotCommand", "ActionStatus",
            "ActionCommand", "EpisodeRequest", "NaoqiExpression")  # dependencies first
HRI_PACKAGE = "hri_msgs"  # ROS4HRI's types, the subset the REP-155 topics use
HRI_MESSAGES = ("EngagementLevel", "Expression", "Gaze", "IdsList")


def type_name(message: str, package: str = PACKAGE) -> str:
    return f"{package}/msg/{message}"


def definition(message: str, package: str = PACKAGE) -> str:
    return (resources.files(__package__) / "interfaces" / package / f"{message}.msg").read_text()


def definitions() -> dict[str, str]:
    """``{"socialdqn_msgs/msg/StateRef": text, ..., "hri_msgs/msg/Gaze": text, ...}`` in dependency order."""
    return {**{type_name(message): definition(message) for message in MESSAGES},
            **{type_name(message, HRI_PACKAGE): definition(message, HRI_PACKAGE) for message in HRI_MESSAGES}}
