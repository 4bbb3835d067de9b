"""Camera styles: how the simulated world is drawn, apart from what happens in it.

Every style renders the same :class:`Scene` (the world state a camera can see) and none of them
draws from the world's random stream, so a policy can be evaluated in any style under exactly the
same dynamics. Training presets may use only :data:`TRAINING_STYLES`; the held-out style is made by
separate code (``sim_human.heldout``) for measuring transfer, and ``socialdqn`` refuses it for
training (``socialdqn_agent.config``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

if TYPE_CHECKING:
    from sim_human.camera import Camera
    from sim_human.config import SimConfig

FLAT, RANDOMIZED, HELDOUT = "flat", "randomized", "heldout"
TRAINING_STYLES = (FLAT, RANDOMIZED)
STYLES = (*TRAINING_STYLES, HELDOUT)


class Scene(NamedTuple):
    """One frame's view: yaws are world angles (radians) except ``head_yaw`` (robot-relative). A
    NamedTuple, as one is built per frame (eight per env step), at a third of a frozen dataclass's cost."""

    head_yaw: float
    robot_xy: tuple[float, float]
    robot_yaw: float
    human_xy: tuple[float, float]
    human_yaw: float
    human_head_yaw: float
    group: str  # the person's emotion group (neutral / positive / negative): what their face shows


class Renderer(Protocol):
    """Draws scenes as (camera_height, camera_width) uint8 grey frames."""

    def seed(self, seed: int) -> None:
        """Restart the style's own random stream (``SocialEnv.reset(seed=...)`` calls it)."""

    def new_episode(self) -> None:
        """Draw what is fixed for an episode (room, lighting, the person's appearance, camera pose)."""

    def render(self, scene: Scene) -> np.ndarray: ...

    def get_state(self) -> dict[str, Any]:
        """The random stream's position (plain data for a checkpoint), so a resumed run draws on exactly."""

    def set_state(self, state: dict[str, Any]) -> None:
        """Go back to a position :meth:`get_state` returned."""


def make_renderer(config: SimConfig, camera: Camera) -> Renderer:
    """The renderer of ``config.camera_style``; ``camera`` is the flat one (and the geometry of all)."""
    if config.camera_style == FLAT:
        return camera
    if config.camera_style == RANDOMIZED:
        from sim_human.randomized import RandomizedCamera

        return RandomizedCamera(config, camera)
    if config.camera_style == HELDOUT:
        from sim_human.heldout import HeldoutCamera

        return HeldoutCamera(config, camera)
    raise ValueError(f"camera_style must be one of {STYLES}, not {config.camera_style!r}")
