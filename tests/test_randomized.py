"""The randomized camera style: seeded variation around the shared projection, legible expressions
up close, the world untouched; and the flat style pinned to its pixels from before the projection
was shared."""

from __future__ import annotations

import hashlib
import math

import pytest
from sim_human.camera import Camera
from sim_human.config import SimConfig
from sim_human.styles import Scene

ROBOT = (0.0, 0.0)

# sha256 (first 16 hex digits) of flat frames rendered by camera.py at commit 29538ea, before the
# projection was shared with the other styles: the refactor must not move a single pixel.
FLAT_PINS = [
    (Scene(0.0, ROBOT, 0.0, (1.2, 0.1), math.pi, math.pi, "neutral"), "bf4b8de4eee851cb"),
    (Scene(0.2, ROBOT, 0.0, (3.0, 0.8), 2.5, 2.9, "positive"), "370c632a31bf215e"),
    (Scene(-0.3, ROBOT, 0.0, (6.0, -1.5), math.pi / 2, 1.2, "negative"), "526e03e71b87dc54"),
    (Scene(0.1, (0.5, -0.2), 0.4, (9.0, 2.0), 0.3, 0.3, "neutral"), "62631ae64bea2ed2"),
    (Scene(0.0, ROBOT, 0.0, (-5.0, 0.0), 0.0, 0.0, "neutral"), "2dfc0bd804ba88ac"),
]


@pytest.mark.parametrize(("scene", "digest"), FLAT_PINS)
def test_the_flat_style_is_pixel_identical_to_before_the_shared_projection(scene: Scene, digest: str) -> None:
    frame = Camera(SimConfig()).render(scene)
    assert hashlib.sha256(frame.tobytes()).hexdigest()[:16] == digest
