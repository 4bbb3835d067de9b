"""The DQN learner: online and target networks, the TD update, target updates and acting.

Fixes the reference's flaws (``docs/reference-implementation.md`` §5): the target starts as a copy of the
online network (1); BatchNorm is consistent (2): the target and acting passes run in eval mode and
the target's running statistics are synced with every target update; only true terminals stop
bootstrapping (4), since the replay stores truncation separately.

``augment: shift`` is DrQ's random shift (RAD's "translate"): each sampled state is padded by
``augment_pad`` pixels with its edges repeated and cropped back at a random offset, the same
offset for its 8 frames, independently for s and s'. It applies to gradient updates only, so
acting and evaluation see the frames as rendered.
"""

from __future__ import annotations

import copy
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from socialdqn_common.state import FRAME_SIZE
from torch import nn

from socialdqn_agent.network import build_network
from socialdqn_agent.policy import explore, state_q_values
from socialdqn_agent.replay import Batch

AUGMENTS = ("none", "shift")
PRECISIONS = ("fp32", "bf16")


@dataclass
class LearnerConfig:
    """The learner's hyper-parameters; their values come from a preset (``socialdqn_agent.config``)."""

    lr: float
    optimizer: str  # adam | rmsprop
    gamma: float
    batch_size: int
    loss: str  # mse | huber
    double_dqn: bool
    grad_clip: float | None  # max gradient L2 norm, or None
    target_update: str  # soft | hard
    tau: float  # soft update rate
    target_update_every: int  # learn calls between target updates
    augment: str  # none | shift (gradient updates only)
    augment_pad: int  # largest shift in pixels: DrQ's 4 of 84 scaled to 198 (9.4)
    # bf16: the update's forward and backward passes under autocast; weights, Adam and loss stay fp32
    precision: str  # fp32 | bf16 (acting and evaluation always run in fp32)

    def __post_init__(self) -> None:
        if self.optimizer not in ("adam", "rmsprop"):
            raise ValueError(f"optimizer must be adam or rmsprop, not {self.optimizer!r}")
        if self.loss not in ("mse", "huber"):
            raise ValueError(f"loss must be mse or huber, not {self.loss!r}")
        if self.target_update not in ("soft", "hard"):
            raise ValueError(f"target_update must be soft or hard, not {self.target_update!r}")
        if not 0 < self.tau <= 1 or self.target_update_every < 1 or self.batch_size < 1:
            raise ValueError("tau must be in (0, 1], target_update_every and batch_size >= 1")
        if self.augment not in AUGMENTS:
            raise ValueError(f"augment must be one of {', '.join(AUGMENTS)}, not {self.augment!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, not {self.precision!r}")
        if not 1 <= self.augment_pad < FRAME_SIZE // 2:
            raise ValueError(f"augment_pad must be between 1 and {FRAME_SIZE // 2 - 1} pixels, "
                             f"not {self.augment_pad}")


def shift_frames(frames: torch.Tensor, shifts: torch.Tensor) -> torch.Tensor:
    """Each sample's frames moved by its own integer (dy, dx), the edge rows and columns repeated into the gap.

    ``frames`` (B, C, H, W) of any dtype, ``shifts`` (B, 2) integers: out[b, :, i, j] =
    frames[b, :, clamp(i - dy), clamp(j - dx)], which is replicate-padding by p and cropping at offset
    (p - dy, p - dx). Per sample, one slice copy of the part that stays in view and one broadcast of the
    edge row and of the edge column into the gap (no padded copy, uint8 stays uint8), written straight
    into the channels_last layout the network runs in: on a CPU a third of the time of one batched gather.
    """
    batch, _, height, width = frames.shape
    if shifts.shape != (batch, 2):
        raise ValueError(f"shifts must be ({batch}, 2), got {tuple(shifts.shape)}")
    out = torch.empty_like(frames, memory_format=torch.channels_last)
    for source, target, (dy, dx) in zip(frames, out, shifts.tolist(), strict=True):
        dy, dx = min(max(dy, 1 - height), height - 1), min(max(dx, 1 - width), width - 1)  # farther: the same
        top, bottom, left, right = max(dy, 0), height + min(dy, 0), max(dx, 0), width + min(dx, 0)  # in view
        target[:, top:bottom, left:right] = source[:, top - dy:bottom - dy, left - dx:right - dx]
        target[:, :top, left:right] = target[:, top:top + 1, left:right]
        target[:, bottom:, left:right] = target[:, bottom - 1:bottom, left:right]
        target[:, :, :left] = target[:, :, left:left + 1]
        target[:, :, right:] = target[:, :, right - 1:right]
    return out


def random_shifts(count: int, pad: int) -> torch.Tensor:
    """(count, 2) shifts, uniform in [-pad, pad], from torch's global CPU generator.

    That generator is the one ``seed_everything`` seeds and the trainer's checkpoints save, so a
    seeded run draws the same shifts on any device and a resumed run continues the same sequence.
    """
    return torch.randint(-pad, pad + 1, (count, 2))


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

    def q_values(self, frames: np.ndarray, emotion: np.ndarray) -> np.ndarray:
        """Q-values of one state (uint8 frames (8, H, W), emotion one-hot) with BatchNorm in eval mode."""
        with self._eval_mode():
            return state_q_values(self.online, frames, emotion, self.device)

    def act(self, frames: np.ndarray, emotion: np.ndarray, epsilon: float, rng: np.random.Generator
            ) -> tuple[int, np.ndarray | None]:
        """Epsilon-greedy action; the Q-values are returned when the network was consulted."""
        random_action = explore(rng, epsilon)
        if random_action is not None:
            return random_action, None
        q = self.q_values(frames, emotion)
        return int(np.argmax(q)), q

    # --- learning ---
    def _frames_tensor(self, frames: np.ndarray) -> torch.Tensor:
        """uint8 states on the device; the network converts them into its channels_last staging tensor."""
        return torch.from_numpy(frames).to(self.device)

    def _update_frames(self, frames: np.ndarray) -> torch.Tensor:
        """A sampled batch of states as the gradient update sees them (shifted when ``augment`` is shift)."""
        if self.config.augment == "none":
            return self._frames_tensor(frames)
        shifts = random_shifts(len(frames), self.config.augment_pad)  # read on the host, per sample
        return shift_frames(torch.from_numpy(frames).to(self.device), shifts)

    def _autocast(self):
        """bf16 autocast on this device when ``precision`` is bf16 (CPUs with AVX-512 bf16/AMX, recent GPUs)."""
        return torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.config.precision == "bf16")

    def update(self, batch: Batch) -> dict[str, float]:
        cfg = self.config
        frames, next_frames = self._update_frames(batch.frames), self._update_frames(batch.next_frames)
        emotion = torch.from_numpy(batch.emotion).to(self.device)
        next_emotion = torch.from_numpy(batch.next_emotion).to(self.device)
        action = torch.from_numpy(batch.action).to(self.device)
        reward = torch.from_numpy(batch.reward).to(self.device)
        not_done = 1.0 - torch.from_numpy(batch.terminated).to(self.device)

        with torch.no_grad(), self._autocast():
            next_q_target = self.target(next_frames, next_emotion).float()
            if cfg.double_dqn:
                with self._eval_mode():
                    best = self.online(next_frames, next_emotion).argmax(dim=1, keepdim=True)
                next_value = next_q_target.gather(1, best).squeeze(1)
            else:
                next_value = next_q_target.max(dim=1).values
        target = reward + cfg.gamma * not_done * next_value

        self.online.train()
        with self._autocast():
            q = self.online(frames, emotion).float().gather(1, action.unsqueeze(1)).squeeze(1)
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
