"""The acting policy of the agent node: epsilon-greedy over a Q-network, refusing non-finite Q-values."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from socialdqn_common.actions import ACTIONS

SAFE_ACTION = ACTIONS.index("wait")


@torch.no_grad()
def state_q_values(network: torch.nn.Module, frames: np.ndarray, emotion: np.ndarray, device: str | torch.device
                   ) -> np.ndarray:
    """Q-values of one state (uint8 frames (8, H, W), emotion one-hot), in the network's current mode."""
    x = torch.from_numpy(frames[None]).to(device)
    e = torch.from_numpy(np.asarray(emotion, np.float32)[None]).to(device)
    return network(x, e)[0].float().cpu().numpy()


def explore(rng: np.random.Generator, epsilon: float) -> int | None:
    """The epsilon-greedy draw, the same in training and on the robot: a uniformly random action with
    probability ``epsilon`` (one uniform draw, then one integer draw), else None (act greedily)."""
    if rng.random() < epsilon:
        return int(rng.integers(0, len(ACTIONS)))
    return None


@dataclass
class Decision:
    action: int
    q_values: list[float]  # empty when the network's output was unusable
    epsilon: float
    explored: bool
    fallback: str = ""  # why the network's choice was overridden ("" = it was not)


@dataclass
class EpsilonSchedule:
    """Linear from ``start`` to ``end`` over ``decay_steps`` decisions (constant when decay_steps is 0)."""

    start: float = 0.0
    end: float = 0.0
    decay_steps: int = 0

    def __post_init__(self) -> None:
        if not (0.0 <= self.start <= 1.0 and 0.0 <= self.end <= 1.0) or self.decay_steps < 0:
            raise ValueError(f"epsilon must lie in [0, 1] and decay_steps be >= 0, got {self}")

    def value(self, decisions: int) -> float:
        if self.decay_steps == 0:
            return self.start
        fraction = min(1.0, decisions / self.decay_steps)
        return self.start + fraction * (self.end - self.start)


class Policy:
    def __init__(self, network: torch.nn.Module, schedule: EpsilonSchedule, seed: int = 0,
                 device: str = "cpu") -> None:
        self.network = network.to(device).eval()
        self.schedule = schedule
        self.device = device
        self.rng = np.random.default_rng(seed)
        self.decisions = 0

    def q_values(self, frames: np.ndarray, emotion: np.ndarray) -> np.ndarray:
        return state_q_values(self.network, frames, emotion, self.device)

    def decide(self, frames: np.ndarray, emotion: np.ndarray) -> Decision:
        epsilon = self.schedule.value(self.decisions)
        self.decisions += 1
        q = self.q_values(frames, emotion)
        if not np.all(np.isfinite(q)):
            return Decision(SAFE_ACTION, [], epsilon, False, fallback="non-finite Q-values")
        random_action = explore(self.rng, epsilon)
        if random_action is not None:
            return Decision(random_action, q.tolist(), epsilon, True)
        return Decision(int(np.argmax(q)), q.tolist(), epsilon, False)
