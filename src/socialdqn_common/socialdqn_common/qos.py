"""QoS profiles that more than one node must agree on (rclpy imported lazily, as in ``runtime``)."""

from __future__ import annotations

from typing import Any

from socialdqn_common import topics

AGENT_HISTORY = 100  # the agent's recent outputs kept for late joiners: minutes of steps at real time
# what the agent publishes with agent_output()
AGENT_OUTPUTS = (topics.ACTION, topics.Q_VALUES, topics.EPISODE, topics.STEP)


def agent_output() -> Any:
    """The agent's outputs (actions, Q-values, episode requests, step records): reliable and transient
    local, so a recorder that starts with the agent, or a few seconds after it, still gets the first
    ones. Subscribers that only act on new messages (the bridge) subscribe volatile and get no history."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=AGENT_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def agent_output_recording() -> Any:
    """How a recorder subscribes to the agent's outputs: :func:`agent_output`'s reliability and
    durability, so the history the agent keeps reaches a recorder that starts after it, and keep-all,
    so the recorder drops nothing that arrives faster than it writes."""
    from rclpy.qos import HistoryPolicy

    profile = agent_output()
    profile.history = HistoryPolicy.KEEP_ALL
    return profile
