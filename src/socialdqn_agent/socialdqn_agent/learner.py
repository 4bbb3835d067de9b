"""The DQN learner: online and target networks, the TD update, target updates and acting.

Fixes the reference's flaws (``socialdqn-reference.md`` §5): the target starts as a copy of the
online network (1); BatchNorm is consistent (2): the target and acting passes run in eval mode and
the target's running statistics are synced with every target update; only true terminals stop
bootstrapping (4), since the replay stores truncation separately.
"""

from __future__ import annotations

import copy
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from socialdqn_agent.network import build_network
from socialdqn_agent.replay import Batch


@dataclass
class LearnerConfig:
    lr: float = 2.5e-4
    optimizer: str = "adam"  # adam | rmsprop
    gamma: float = 0.99
    batch_size: int = 64
    loss: str = "mse"  # mse | huber
    double_dqn: bool = False
    grad_clip: float | None = None  # max gradient L2 norm, or None
    target_update: str = "soft"  # soft | hard
    tau: float = 1e-3  # soft update rate
    target_update_every: int = 1  # learn calls between target updates

    def __post_init__(self) -> None:
        if self.optimizer not in ("adam", "rmsprop"):
            raise ValueError(f"optimizer must be adam or rmsprop, not {self.optimizer!r}")
        if self.loss not in ("mse", "huber"):
            raise ValueError(f"loss must be mse or huber, not {self.loss!r}")
        if self.target_update not in ("soft", "hard"):
            raise ValueError(f"target_update must be soft or hard, not {self.target_update!r}")
        if not 0 < self.tau <= 1 or self.target_update_every < 1 or self.batch_size < 1:
            raise ValueError("tau must be in (0, 1], target_update_every and batch_size >= 1")


def default_device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class DQNLearner:
    def __init__(self, config: LearnerConfig, social: bool = True, num_emotions: int = 4,
                 device: torch.device | str | None = None) -> None:
        self.config = config
        self.device = torch.device(device) if device is not None else default_device()
        self.online = build_network(social, num_emotions).to(self.device, memory_format=torch.channels_last)
        self.target = copy.deepcopy(self.online)
        self.target.eval()
        for parameter in self.target.parameters():
            parameter.requires_grad_(False)
        params = self.online.parameters()
        if config.optimizer == "adam":
            self.optimizer: torch.optim.Optimizer = torch.optim.Adam(params, lr=config.lr)
        else:
            self.optimizer = torch.optim.RMSprop(params, lr=config.lr)
        self.learn_calls = 0

    # --- acting ---
    @contextmanager
    def _eval_mode(self):
        was_training = self.online.training
        self.online.eval()
        try:
            yield
        finally:
            self.online.train(was_training)

    @torch.no_grad()
    def q_values(self, frames: np.ndarray, emotion: np.ndarray) -> np.ndarray:
        """Q-values of one state (uint8 frames (8, H, W), emotion one-hot) with BatchNorm in eval mode."""
        with self._eval_mode():
            x = self._frames_tensor(frames[None])
            e = torch.as_tensor(emotion[None], dtype=torch.float32, device=self.device)
            return self.online(x, e)[0].cpu().numpy()

    def act(self, frames: np.ndarray, emotion: np.ndarray, epsilon: float, rng: np.random.Generator
            ) -> tuple[int, np.ndarray | None]:
        """Epsilon-greedy action; the Q-values are returned when the network was consulted."""
        if rng.random() < epsilon:
            return int(rng.integers(0, 4)), None
        q = self.q_values(frames, emotion)
        return int(np.argmax(q)), q

    # --- learning ---
    def _frames_tensor(self, frames: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(frames).to(self.device).contiguous(memory_format=torch.channels_last)

    def update(self, batch: Batch) -> dict[str, float]:
        cfg = self.config
        frames, next_frames = self._frames_tensor(batch.frames), self._frames_tensor(batch.next_frames)
        emotion = torch.from_numpy(batch.emotion).to(self.device)
        next_emotion = torch.from_numpy(batch.next_emotion).to(self.device)
        action = torch.from_numpy(batch.action).to(self.device)
        reward = torch.from_numpy(batch.reward).to(self.device)
        not_done = 1.0 - torch.from_numpy(batch.terminated).to(self.device)

        with torch.no_grad():
            next_q_target = self.target(next_frames, next_emotion)
            if cfg.double_dqn:
                with self._eval_mode():
                    best = self.online(next_frames, next_emotion).argmax(dim=1, keepdim=True)
                next_value = next_q_target.gather(1, best).squeeze(1)
            else:
                next_value = next_q_target.max(dim=1).values
            target = reward + cfg.gamma * not_done * next_value

        self.online.train()
        q = self.online(frames, emotion).gather(1, action.unsqueeze(1)).squeeze(1)
        loss = F.mse_loss(q, target) if cfg.loss == "mse" else F.smooth_l1_loss(q, target)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = float("nan")
        if cfg.grad_clip is not None:
            grad_norm = float(nn.utils.clip_grad_norm_(self.online.parameters(), cfg.grad_clip))
        self.optimizer.step()
        self.learn_calls += 1
        if self.learn_calls % cfg.target_update_every == 0:
            self.update_target()
        return {"loss": loss.item(), "q_mean": q.detach().mean().item(), "grad_norm": grad_norm}

    @torch.no_grad()
    def update_target(self) -> None:
        """Soft (Polyak) or hard update of the weights; BatchNorm running statistics are copied."""
        tau = self.config.tau if self.config.target_update == "soft" else 1.0
        for target_p, online_p in zip(self.target.parameters(), self.online.parameters(), strict=True):
            target_p.lerp_(online_p, tau)
        for target_b, online_b in zip(self.target.buffers(), self.online.buffers(), strict=True):
            target_b.copy_(online_b)

    # --- persistence ---
    def state_dict(self) -> dict:
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "learn_calls": self.learn_calls,
        }

    def load_state_dict(self, state: dict) -> None:
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.learn_calls = int(state["learn_calls"])
