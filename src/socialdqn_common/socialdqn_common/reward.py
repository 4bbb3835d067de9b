"""The one reward function, used by the in-process environment, the recorder and offline training.

SimDRLSR computes the reward from the events of the action window with a table the agent sends
(``reward <name>:<v>``); the values default to the SocialDQN paper's Table 1.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from socialdqn_common.settings import dataclass_from_dict


@dataclass(frozen=True)
class RewardTable:
    hs_success: float = 1.0  # handshake, hand touched
    hs_fail: float = -0.2  # handshake, no touch
    eg_success: float = 0.0  # wave with mutual attention (0 on purpose: paper §4.5)
    eg_fail: float = -0.1  # wave without it
    neutral: float = 0.0  # wait and look
    ep_fail: float = -1.0  # episode timed out without a successful handshake

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> RewardTable:
        return dataclass_from_dict(cls, values, "reward")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def action_reward(table: RewardTable, action: str, hand_touch: bool, eye_gaze: bool) -> float:
    """Reward of one action from the events of its window (touch and gaze, never the reward sign)."""
    if action == "handshake":
        return table.hs_success if hand_touch else table.hs_fail
    if action == "wave":
        return table.eg_success if eye_gaze else table.eg_fail
    if action in ("wait", "look"):
        return table.neutral
    raise ValueError(f"unknown action {action!r}")


@dataclass(frozen=True)
class StepOutcome:
    """What one finished action means for learning: its reward and whether the episode ends."""

    action_reward: float
    timeout_penalty: float
    terminated: bool
    truncated: bool

    @property
    def reward(self) -> float:
        """The reward the learner stores: the action's own plus any time-out penalty."""
        return self.action_reward + self.timeout_penalty


def step_outcome(table: RewardTable, action: str, hand_touch: bool, eye_gaze: bool, step: int,
                 max_steps: int) -> StepOutcome:
    """Step ``step`` (1-based) of an episode: terminated on a touched handshake, truncated at ``max_steps``.

    The in-process environment and the agent node call this; the offline dataset, which reads the
    truncation from the recording, checks recorded steps with the same :func:`is_terminal`,
    :func:`action_reward` and :func:`timeout_penalty`.
    """
    reward = action_reward(table, action, hand_touch, eye_gaze)
    terminated = is_terminal(action, hand_touch)
    truncated = not terminated and step >= max_steps
    return StepOutcome(reward, timeout_penalty(table, truncated, terminated), terminated, truncated)


def is_terminal(action: str, hand_touch: bool) -> bool:
    """The terminal rule: the episode ends on a handshake the person took (the hand was touched)."""
    return action == "handshake" and hand_touch


def timeout_penalty(table: RewardTable, truncated: bool, handshake_success: bool) -> float:
    """``ep_fail`` on a time-out without success, added to (not replacing) the last step's reward.

    The reference overwrote the last reward with ep_fail even after a successful handshake (flaw 3,
    ``docs/reference-implementation.md`` §5).
    """
    return table.ep_fail if truncated and not handshake_success else 0.0
