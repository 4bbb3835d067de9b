"""The SocialDQN Q-network (``network/SDQNetwork.py``) and its image-only ablation.

Layers, widths and state_dict keys follow the reference exactly; two of its flaws
(``docs/reference-implementation.md`` §5) are fixed: the flatten size comes from a dummy forward pass instead of
being hard-coded, and the unused head is
dropped from the social network's checkpoints. uint8 frames are accepted directly: the 1/255
scaling is folded into the first convolution's weights, which avoids a full-batch float division.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from socialdqn_common.actions import ACTIONS
from socialdqn_common.state import FRAME_SIZE, FRAMES
from torch import nn

NUM_ACTIONS = len(ACTIONS)


def _conv_stream(in_channels: int) -> nn.Sequential:
    """Three conv + BatchNorm + ReLU + 2x2 max-pool blocks (keys features.{0,1,4,5,8,9})."""
    return nn.Sequential(
        nn.Conv2d(in_channels, 16, kernel_size=9, stride=3, padding=1),
        nn.BatchNorm2d(16),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(16, 32, kernel_size=5),
        nn.BatchNorm2d(32),
        nn.ReLU(),
        nn.MaxPool2d(2),
        nn.Conv2d(32, 64, kernel_size=5),
        nn.BatchNorm2d(64),
        nn.ReLU(),
        nn.MaxPool2d(2),
    )


class _ImageFeatures(nn.Module):
    def __init__(self, frames: int, frame_size: int) -> None:
        super().__init__()
        self.frames, self.frame_size = frames, frame_size
        self._staging: dict[tuple, torch.Tensor] = {}  # see _staged
        self.features = _conv_stream(frames)
        with torch.no_grad():
            self.flat_size = self.features(torch.zeros(1, frames, frame_size, frame_size)).numel()

    def image_features(self, frames: torch.Tensor) -> torch.Tensor:
        """Flattened conv features; uint8 input in [0, 255] is equivalent to float input in [0, 1]."""
        if frames.dim() != 4 or frames.shape[1:] != (self.frames, self.frame_size, self.frame_size):
            raise ValueError(
                f"frames must be (B, {self.frames}, {self.frame_size}, {self.frame_size}), got {tuple(frames.shape)}"
            )
        if frames.dtype == torch.uint8:
            conv = self.features[0]
            x = F.conv2d(self._staged(frames), conv.weight * (1.0 / 255.0), conv.bias, conv.stride, conv.padding)
            x = self.features[1:](x)
        else:
            x = self.features(frames)
        return torch.flatten(x, 1)

    def _staged(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 frames converted into a tensor kept for the next call of the same shape, dtype and device.

        A batch of 64 states is 80 MB as float32; glibc serves blocks that large with a fresh mmap, and
        faulting in a new one each update cost more than the conversion itself. Under autocast the
        frames are staged in its dtype (bf16: half the bytes, no second cast). A later call of the same
        shape overwrites the tensor; autograd's version check raises if a pass still to be
        backpropagated saved it.
        """
        device_type = frames.device.type
        dtype = torch.get_autocast_dtype(device_type) if torch.is_autocast_enabled(device_type) else torch.float32
        key = (tuple(frames.shape), dtype, frames.device)
        staged = self._staging.get(key)
        if staged is None:
            staged = self._staging[key] = torch.empty(frames.shape, dtype=dtype, device=frames.device,
                                                      memory_format=torch.channels_last)
        return staged.copy_(frames)

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())


class SocialDQN(_ImageFeatures):
    """Two streams: conv features -> fc1 (256) and emotion one-hot -> linear (256), concat -> fc2 (128) -> Q."""

    social = True

    def __init__(self, num_emotions: int = 4, frames: int = FRAMES, frame_size: int = FRAME_SIZE) -> None:
        super().__init__(frames, frame_size)
        self.num_emotions = num_emotions
        self.fc1 = nn.Sequential(nn.Linear(self.flat_size, 256), nn.ReLU())
        self.linear = nn.Sequential(nn.Linear(num_emotions, 256), nn.ReLU())
        self.fc2 = nn.Sequential(nn.Linear(512, 128), nn.ReLU())
        self.classifier = nn.Sequential(nn.Linear(128, NUM_ACTIONS))

    def forward(self, frames: torch.Tensor, emotion: torch.Tensor) -> torch.Tensor:
        if emotion.dim() != 2 or emotion.shape[1] != self.num_emotions:
            raise ValueError(f"emotion must be (B, {self.num_emotions}), got {tuple(emotion.shape)}")
        image = self.fc1(self.image_features(frames))
        social = self.linear(emotion.float())
        return self.classifier(self.fc2(torch.cat((image, social), dim=1)))


class ImageOnlyDQN(_ImageFeatures):
    """"Without social signals": the reference's ``image_classifier`` path, emotion ignored."""

    social = False

    def __init__(self, num_emotions: int = 4, frames: int = FRAMES, frame_size: int = FRAME_SIZE) -> None:
        super().__init__(frames, frame_size)
        self.num_emotions = num_emotions
        self.image_classifier = nn.Sequential(nn.Linear(self.flat_size, 256), nn.ReLU(), nn.Linear(256, NUM_ACTIONS))

    def forward(self, frames: torch.Tensor, emotion: torch.Tensor | None = None) -> torch.Tensor:
        return self.image_classifier(self.image_features(frames))


def build_network(social: bool = True, num_emotions: int = 4) -> SocialDQN | ImageOnlyDQN:
    return (SocialDQN if social else ImageOnlyDQN)(num_emotions=num_emotions)
