"""Camera styles: one world drawn several ways; the held-out style is never reachable from training."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from sim_human.config import SimConfig
from socialdqn_agent.config import build_config
from socialdqn_agent.presets import ConfigError, preset_names


@pytest.mark.parametrize("preset", preset_names())
def test_no_preset_trains_on_the_held_out_style(preset: str) -> None:
    assert build_config(preset).env.camera_style in ("flat", "randomized")
    with pytest.raises(ConfigError, match="'heldout' is for evaluation only"):
        build_config(preset, ["env.camera_style=heldout"])


def test_an_unknown_style_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match=r"camera_style must be one of \('flat', 'randomized', 'heldout'\)"):
        SimConfig(camera_style="cartoon")


TRAIN_AND_LIST_MODULES = """
import sys
from socialdqn_agent.cli import main
code = main(sys.argv[1:])
print(code, sorted(name for name in sys.modules if name.startswith("sim_human")))
"""


@pytest.mark.parametrize("style", ["flat", "randomized"])
def test_training_never_imports_the_held_out_style(style: str, tmp_path: Path) -> None:
    """A one-episode ``socialdqn train`` in a fresh interpreter: the renderer is loaded, sim_human.heldout not."""
    done = subprocess.run([sys.executable, "-c", TRAIN_AND_LIST_MODULES, "train", "--preset", "fast", "--episodes",
                           "1", "--runs-dir", str(tmp_path), "--no-progress", "--device", "cpu", "--set",
                           "env.max_steps=2", "--set", f"env.camera_style={style}"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    code, modules = done.stdout.splitlines()[-1].split(" ", 1)
    assert code == "0"
    assert "'sim_human.camera'" in modules and ("'sim_human.randomized'" in modules) == (style == "randomized")
    assert "sim_human.heldout" not in modules


@pytest.mark.parametrize("style", ["randomized", "heldout"])
def test_a_renderer_set_back_to_its_state_draws_the_same_frames(style: str) -> None:
    """What a checkpoint keeps of the renderer (the seed, its stream, the frame draws not yet used)
    is enough to draw on exactly: a fresh renderer set to the state draws the same episodes."""
    from sim_human.env import SocialEnv

    def frames(env: SocialEnv, episodes: int) -> list:
        out = []
        for _ in range(episodes):
            env.reset()
            out += [env.render_frame() for _ in range(7)]  # the state is then taken mid-block of frame draws
        return out

    first = SocialEnv(SimConfig(camera_style=style))
    first.reset(seed=5)
    frames(first, 2)
    state, world = first.renderer.get_state(), first.rng.getstate()
    expected = frames(first, 3)
    second = SocialEnv(SimConfig(camera_style=style))  # a new process's renderer, on another stream
    second.rng.setstate(world)
    second.renderer.set_state(state)
    drawn = frames(second, 3)
    assert all((a == b).all() for a, b in zip(drawn, expected, strict=True))
    fresh = SocialEnv(SimConfig(camera_style=style))
    fresh.rng.setstate(world)
    assert not all((a == b).all() for a, b in zip(frames(fresh, 3), expected, strict=True))
