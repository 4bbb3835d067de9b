"""Camera styles: one world drawn several ways; the held-out style is never reachable from training."""

from __future__ import annotations

import pytest
from sim_human.config import SimConfig
from socialdqn_agent.config import ConfigError, build_config, preset_names


@pytest.mark.parametrize("preset", preset_names())
def test_no_preset_trains_on_the_held_out_style(preset: str) -> None:
    assert build_config(preset).env.camera_style in ("flat", "randomized")
    with pytest.raises(ConfigError, match="'heldout' is for evaluation only"):
        build_config(preset, ["env.camera_style=heldout"])


def test_an_unknown_style_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match=r"camera_style must be one of \('flat', 'randomized', 'heldout'\)"):
        SimConfig(camera_style="cartoon")
