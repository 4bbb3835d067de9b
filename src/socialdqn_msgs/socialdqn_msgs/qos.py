"""QoS profiles that more than one node must agree on (rclpy imported lazily, as in ``runtime``)."""

from __future__ import annotations

from typing import Any

AGENT_HISTORY = 100  # the agent's recent outputs kept for late joiners: minutes of steps at real time


def agent_output() -> Any:
    """The agent's outputs (actions, Q-values, episode requests, step records): reliable and transient
    local, so a recorder that starts with the agent, or a few seconds after it, still gets the first
    ones. Subscribers that only act on new messages (the bridge) subscribe volatile and get no history."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=AGENT_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
