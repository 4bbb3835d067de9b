"""One world seen by two cameras: every captured frame rendered in the env's style and in a second one.

Distillation across renderers (``socialdqn distill``) needs the same state in both pictures: a teacher
reads the style it was trained in, a student learns to read another. Both styles render the same
:class:`~sim_human.styles.Scene`, and no style draws from the world's random stream, so the world, and
the env's own frames, are exactly those of a plain :class:`SocialEnv` with the same seed.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np
from socialdqn_common.state import to_network_frame

from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.styles import TRAINING_STYLES, make_renderer


class PairedEnv(SocialEnv):
    """A :class:`SocialEnv` whose observations also come rendered in ``second_style`` (:meth:`second_frames`)."""

    def __init__(self, config: SimConfig, second_style: str, **kwargs) -> None:
        if second_style not in TRAINING_STYLES:  # the held-out style stays out of everything that trains
            raise ValueError(f"the second style must be one of {TRAINING_STYLES}, not {second_style!r}")
        super().__init__(config, **kwargs)
        self.second_style = second_style
        self.second_renderer = make_renderer(replace(self.config, camera_style=second_style), self.camera)
        self._second: deque[np.ndarray] = deque(maxlen=self.config.frames_per_state)  # the last state's

    def reset_world(self, seed: int | None = None) -> None:
        if seed is not None:
            self.second_renderer.seed(seed)
        super().reset_world(seed)
        self.second_renderer.new_episode()

    def render_frame(self) -> np.ndarray:
        scene = self.scene()
        self._second.append(to_network_frame(self.second_renderer.render(scene), self.config.frame_size))
        return self.renderer.render(scene)

    def second_frames(self) -> np.ndarray:
        """The last observation's frames in the second style, (frames, size, size) uint8, oldest first."""
        if len(self._second) < self.config.frames_per_state:
            raise RuntimeError("no observation captured yet: call reset() first")
        return np.stack(self._second)
