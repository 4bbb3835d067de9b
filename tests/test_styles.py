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


@pytest.mark.parametrize(("style", "size"), [("randomized", (320, 240)), ("heldout", (320, 240)),
                                           ("randomized", (640, 480)), ("heldout", (640, 480))])
def test_a_renderer_set_back_to_its_state_draws_the_same_frames(style: str, size: tuple[int, int]) -> None:
    """What a checkpoint keeps of the renderer (the seed, its stream, the frame draws not yet used)
    is enough to draw on exactly: a fresh renderer set to the state draws the same episodes."""
    from sim_human.env import SocialEnv

    def frames(env: SocialEnv, episodes: int) -> list:
        out = []
        for _ in range(episodes):
            env.reset()
            out += [env.render_frame() for _ in range(7)]  # the state is then taken mid-block of frame draws
        return out

    config = SimConfig(camera_style=style, camera_width=size[0], camera_height=size[1])
    first = SocialEnv(config)
    first.reset(seed=5)
    frames(first, 2)
    state, world = first.renderer.get_state(), first.rng.getstate()
    expected = frames(first, 3)
    second = SocialEnv(config)  # a new process's renderer, on another stream
    second.rng.setstate(world)
    second.renderer.set_state(state)
    drawn = frames(second, 3)
    assert all((a == b).all() for a, b in zip(drawn, expected, strict=True))
    fresh = SocialEnv(config)
    fresh.rng.setstate(world)
    assert not all((a == b).all() for a, b in zip(frames(fresh, 3), expected, strict=True))


# the camera's own artefacts off: what is left is the room and the person, which must not depend on the mode
QUIET = {"dr_noise_std": 0.0, "dr_flicker": 0.0, "dr_compression": 0.0, "dr_motion_blur": 0.0}


def _both_modes(style: str, overrides: dict) -> tuple:
    from sim_human.camera import Camera
    from sim_human.styles import make_renderer

    def renderer(width: int, height: int):
        config = SimConfig(camera_style=style, camera_width=width, camera_height=height, **overrides)
        drawn = make_renderer(config, Camera(config))
        drawn.seed(5)
        return drawn

    return renderer(320, 240), renderer(640, 480)


def _scenes(rng, count: int) -> list:
    """People 1-10 m away, up to 2 m aside, turned every way, the head yawed up to 0.4 rad."""
    import numpy as np
    from sim_human.styles import Scene

    return [Scene(float(rng.uniform(-0.4, 0.4)), (0.0, 0.0), 0.0,
                  (float(rng.uniform(1.0, 10.0)), float(rng.uniform(-2.0, 2.0))), float(np.pi + rng.uniform(-1.5, 1.5)),
                  float(np.pi + rng.uniform(-0.5, 0.5)), str(rng.choice(["neutral", "positive", "negative"])))
            for _ in range(count)]


@pytest.mark.parametrize(("style", "overrides", "mean_limit", "max_limit"), [
    # grey levels per frame, measured over these 120 frames (mean, worst): flat 0.3, 0.6 (the person's edges;
    # 14-17 when the room was laid out in frame pixels); randomized 0.6, 4.6 (edges, a fine wall pattern
    # resampled; 40 on average when the draws depended on the frame size, 1.9 and 16.6 while its room was
    # stretched to a strip a few columns narrower); held-out before its sensor 4.8, 6.3 (edges, the floor
    # texture's aliasing, the person's mip level; about 30 before)
    ("flat", {}, 1.0, 2.0),
    ("randomized", QUIET, 1.2, 8.0),
    ("heldout", {}, 6.0, 9.0),
])
def test_a_640x480_frame_averaged_down_shows_what_the_320x240_frame_does(style: str, overrides: dict,
                                                                         mean_limit: float, max_limit: float) -> None:
    """One room and person in both of Pepper's camera modes: the robot's perception reads 640x480 and the
    agent averages it down to 320x240 (socialdqn_common.state), so the simulator's two modes must agree."""
    import cv2
    import numpy as np

    qvga, vga = _both_modes(style, overrides)
    rng = np.random.default_rng(1)
    gaps = []
    for _ in range(12):
        qvga.new_episode()
        vga.new_episode()
        for scene in _scenes(rng, 10):
            small = (qvga.draw if style == "heldout" else qvga.render)(scene)  # heldout: before its sensor
            large = (vga.draw if style == "heldout" else vga.render)(scene)
            assert large.shape == (480, 640)
            averaged = cv2.resize(large, (320, 240), interpolation=cv2.INTER_AREA)
            gaps.append(np.abs(small.astype(np.float32) - averaged).mean())
    assert np.mean(gaps) < mean_limit and max(gaps) < max_limit, (np.mean(gaps), max(gaps))


@pytest.mark.parametrize("style", ["randomized", "heldout"])
def test_both_camera_modes_draw_the_same_numbers_from_the_styles_stream(style: str) -> None:
    """With every artefact on, a 640x480 renderer takes what a 320x240 one takes from the stream, episode
    by episode and frame by frame (its finer sensor noise comes from a stream of its own)."""
    import numpy as np

    qvga, vga = _both_modes(style, {})
    rng = np.random.default_rng(2)
    for _ in range(6):
        qvga.new_episode()
        vga.new_episode()
        for scene in _scenes(rng, 9):
            qvga.render(scene)
            vga.render(scene)
        assert vga.rng.bit_generator.state == qvga.rng.bit_generator.state


def test_the_randomized_face_shows_its_expression_at_the_same_distances_in_both_modes() -> None:
    """Expressions are drawn from a face radius in the 320-wide frame's pixels (about 7 m), not in the
    mode's own: at 8 m the 640x480 face is 8 px in radius, yet as plain as the 320x240 one, which is 4."""
    import numpy as np
    from sim_human.styles import Scene

    def face(renderer, metres: float, group: str) -> np.ndarray:
        return renderer.render(Scene(0.0, (0.0, 0.0), 0.0, (metres, 0.0), np.pi, np.pi, group))

    for renderer in _both_modes("randomized", QUIET):
        renderer.new_episode()
        assert (face(renderer, 2.0, "positive") != face(renderer, 2.0, "negative")).any()
        assert (face(renderer, 8.0, "positive") == face(renderer, 8.0, "negative")).all()
