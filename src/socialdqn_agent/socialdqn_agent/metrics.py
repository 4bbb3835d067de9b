"""Measures of a run's behaviour: success and failure counts judged from the events of each action, never from
the reward's sign, and the share of its advantage over random that survives a change of camera style."""

from __future__ import annotations

from typing import Any

EVENT_KEYS = ("handshake_success", "handshake_fail", "wave_success", "wave_fail")


def new_event_counts() -> dict[str, int]:
    return dict.fromkeys(EVENT_KEYS, 0)


def record_events(counts: dict[str, int], action: str, info: dict[str, Any]) -> None:
    """A handshake succeeds on a hand touch, a wave on mutual attention (eye gaze)."""
    if action == "handshake":
        counts["handshake_success" if info["hand_touch"] else "handshake_fail"] += 1
    elif action == "wave":
        counts["wave_success" if info["eye_gaze"] else "wave_fail"] += 1


def share_kept(greedy: float, random: float, own_greedy: float, own_random: float) -> float | None:
    """``(greedy - random) / (own_greedy - own_random)``: how much of the advantage over random a policy has in its
    own style (``own_*``) it keeps in another; None where it has none to keep."""
    if own_greedy <= own_random:
        return None
    return (greedy - random) / (own_greedy - own_random)
