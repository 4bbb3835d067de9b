"""SocialEnv: gymnasium API, observations, determinism, episode ends, emotion draw and reward."""

from __future__ import annotations

import hashlib
import random
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES, majority_class
from socialdqn_common.reward import RewardTable, step_outcome

Policy = Callable[[dict[str, np.ndarray], dict[str, Any]], int]
INFO_KEYS = {"hand_touch", "eye_gaze", "emotion_group", "human_distance"}
HANDSHAKE, WAVE, WAIT = ACTIONS.index("handshake"), ACTIONS.index("wave"), ACTIONS.index("wait")


def scripted_action(obs: dict[str, np.ndarray], info: dict[str, Any]) -> int:
    """Handshake when the human is close and shows a face (faces the robot), otherwise wave."""
    facing = obs["emotion"][0] == 0.0  # class 0 is no_face
    return HANDSHAKE if info["human_distance"] <= 2.0 and facing else WAVE


def run_episode(env: SocialEnv, seed: int, policy: Policy) -> list[tuple]:
    """(obs, reward, terminated, truncated, info) of every step until the episode ends."""
    obs, info = env.reset(seed=seed)
    steps = []
    while True:
        result = env.step(policy(obs, info))
        steps.append(result)
        obs, _, terminated, truncated, info = result
        if terminated or truncated:
            return steps


def test_gymnasium_api_and_observation_layout() -> None:
    env = SocialEnv()
    obs, info = env.reset(seed=3)
    assert isinstance(info, dict) and set(info) >= INFO_KEYS
    assert env.observation_space.contains(obs)
    assert obs["frames"].dtype == np.uint8 and obs["frames"].shape == (8, 198, 198)
    assert env.action_space.n == 4
    result = env.step(WAVE)
    assert len(result) == 5
    obs, reward, terminated, truncated, info = result
    assert env.observation_space.contains(obs)
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert set(info) >= INFO_KEYS
    assert isinstance(info["hand_touch"], bool) and isinstance(info["eye_gaze"], bool)
    assert info["emotion_group"] in ("neutral", "positive", "negative")
    assert info["human_distance"] >= 0.0
    env.step(np.int64(HANDSHAKE))  # numpy integers are valid actions


@pytest.mark.parametrize("num_classes", [2, 4, 8])
def test_emotion_is_a_float32_one_hot_of_the_frame_majority(num_classes: int) -> None:
    env = SocialEnv(SimConfig(num_emotion_classes=num_classes))
    obs, info = env.reset(seed=1)
    for _ in range(3):
        emotion = obs["emotion"]
        assert emotion.dtype == np.float32 and emotion.shape == (num_classes,)
        assert set(np.unique(emotion)) <= {0.0, 1.0} and emotion.sum() == 1.0
        assert len(info["frame_labels"]) == 8
        assert int(emotion.argmax()) == majority_class(info["frame_labels"], num_classes)
        assert len(CLASS_NAMES[num_classes]) == num_classes
        obs, _, _, _, info = env.step(WAVE)


def test_same_seed_and_actions_give_identical_episodes() -> None:
    actions = [random.Random(5).randrange(4) for _ in range(12)]
    runs = []
    for _ in range(2):
        env = SocialEnv()
        obs, info = env.reset(seed=42)
        trace = [(obs, 0.0, False, False, info)]
        for action in actions:
            trace.append(env.step(action))
            if trace[-1][2] or trace[-1][3]:
                break
        runs.append(trace)
    assert len(runs[0]) == len(runs[1])
    for (obs_a, *rest_a), (obs_b, *rest_b) in zip(*runs, strict=True):
        assert np.array_equal(obs_a["frames"], obs_b["frames"])
        assert np.array_equal(obs_a["emotion"], obs_b["emotion"])
        assert rest_a == rest_b  # reward, terminated, truncated, info


def test_reset_with_the_same_seed_repeats_the_episode_start() -> None:
    env = SocialEnv()
    first, info_a = env.reset(seed=9)
    env.step(WAVE)
    again, info_b = env.reset(seed=9)
    assert np.array_equal(first["frames"], again["frames"]) and info_a == info_b


def test_episode_is_truncated_not_terminated_after_25_steps() -> None:
    env = SocialEnv()
    steps = run_episode(env, seed=0, policy=lambda obs, info: WAIT)
    assert len(steps) == 25
    assert all(not term and not trunc for _, _, term, trunc, _ in steps[:-1])
    _, reward, terminated, truncated, info = steps[-1]
    assert truncated and not terminated
    assert reward == -1.0 and info["timeout_penalty"] == -1.0 and info["action_reward"] == 0.0  # Table 1
    assert all(r == 0.0 for _, r, _, _, _ in steps[:-1])


def test_a_successful_handshake_terminates_the_episode() -> None:
    env = SocialEnv(SimConfig(emotion_override="positive"))
    for seed in range(20):
        steps = run_episode(env, seed, scripted_action)
        if steps[-1][2]:
            break
    else:
        pytest.fail("the scripted policy never shook hands in 20 episodes")
    _, reward, terminated, truncated, info = steps[-1]
    assert terminated and not truncated and len(steps) < 25
    assert info["action"] == "handshake" and info["hand_touch"]
    assert reward == 1.0 and info["timeout_penalty"] == 0.0
    assert not any(step[4]["hand_touch"] for step in steps[:-1])


def test_emotion_is_fixed_within_an_episode() -> None:
    env = SocialEnv()
    for seed in range(4):
        _, info = env.reset(seed=seed)
        groups = {info["emotion_group"]}
        for action in [random.Random(seed).randrange(4) for _ in range(8)]:
            _, _, terminated, _, info = env.step(action)
            groups.add(info["emotion_group"])
            if terminated:
                break
        assert len(groups) == 1


def test_emotion_is_uniform_over_the_three_groups() -> None:
    env, n = SocialEnv(), 600
    counts = Counter(env.reset(seed=seed)[1]["emotion_group"] for seed in range(n))
    assert set(counts) == {"neutral", "positive", "negative"}
    expected = n / 3
    chi2 = sum((k - expected) ** 2 / expected for k in counts.values())
    assert chi2 < 13.8  # chi-square, 2 degrees of freedom, p = 0.001


def test_emotion_override_fixes_the_group() -> None:
    env = SocialEnv(SimConfig(emotion_override="negative"))
    labels = set()
    for seed in range(10):
        _, info = env.reset(seed=seed)
        assert info["emotion_group"] == "negative"
        labels.update(info["frame_labels"])
    assert labels <= {"sadness", "no_face"}


@pytest.mark.parametrize("action", [4, -1, 1.0, "1", None])
def test_invalid_action_raises_value_error(action: object) -> None:
    env = SocialEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(action)  # type: ignore[arg-type]


# (action, its success event) -> the reward of the table below
CUSTOM_REWARD = {("handshake", True): 2.0, ("handshake", False): -0.3, ("wave", True): 0.4, ("wave", False): -0.15,
                 ("wait", False): 0.05, ("wait", True): 0.05, ("look", False): 0.05, ("look", True): 0.05}


def test_reward_is_the_action_reward_plus_the_timeout_penalty() -> None:
    rewards = RewardTable(hs_success=2.0, hs_fail=-0.3, eg_success=0.4, eg_fail=-0.15, neutral=0.05, ep_fail=-1.5)
    env = SocialEnv(SimConfig(emotion_override="positive"), rewards)
    policy_rng = random.Random(11)
    seen = Counter()
    for seed in range(6):
        for _, reward, terminated, truncated, info in run_episode(
                env, seed, lambda obs, info: scripted_action(obs, info) if policy_rng.random() < 0.7
                else policy_rng.randrange(4)):
            event = info["hand_touch"] if info["action"] == "handshake" else info["eye_gaze"]
            base = CUSTOM_REWARD[(info["action"], event)]
            penalty = -1.5 if truncated else 0.0
            assert not (truncated and terminated)
            assert info["action_reward"] == base and info["timeout_penalty"] == penalty
            assert reward == pytest.approx(base + penalty)
            seen[(info["action"], info["hand_touch"] or info["eye_gaze"], truncated)] += 1
    assert seen[("handshake", True, False)] >= 1 and seen[("wave", True, False)] >= 1


def test_passes_gymnasiums_env_checker() -> None:
    from gymnasium.utils.env_checker import check_env

    check_env(SocialEnv(), skip_render_check=True)


@pytest.mark.parametrize(
    "action, touch, gaze, step, expected",
    [
        ("handshake", True, False, 25, (1.0, 0.0, True, False)),  # success on the last step: no penalty (flaw 3)
        ("handshake", False, True, 25, (-0.2, -1.0, False, True)),
        ("handshake", True, False, 3, (1.0, 0.0, True, False)),
        ("wave", False, True, 25, (0.0, -1.0, False, True)),
        ("wave", False, False, 3, (-0.1, 0.0, False, False)),
        ("look", True, True, 24, (0.0, 0.0, False, False)),  # a touch or gaze during look earns nothing
        ("wait", False, False, 26, (0.0, -1.0, False, True)),
    ],
)
def test_step_outcome_by_hand(action: str, touch: bool, gaze: bool, step: int, expected: tuple) -> None:
    """Table 1's rewards, the -1 time-out penalty added to the last reward, and the episode ends."""
    outcome = step_outcome(RewardTable(), action, touch, gaze, step, 25)
    assert (outcome.action_reward, outcome.timeout_penalty, outcome.terminated, outcome.truncated) == expected
    assert outcome.reward == pytest.approx(expected[0] + expected[1])


def test_step_outcome_refuses_an_unknown_action() -> None:
    with pytest.raises(ValueError, match="dance"):
        step_outcome(RewardTable(), "dance", False, False, 1, 25)


def test_the_old_world_is_bitwise_the_one_before_the_calibration() -> None:
    """``room_scale`` 1.0 with ``idle_action_rule`` robot_last replays the world of every run before
    2026-12-16: 600 random steps (frames, labels, rewards, poses) digest to what that code gave."""
    digest = hashlib.sha256()
    env = SocialEnv(SimConfig(room_scale=1.0, idle_action_rule="robot_last"))
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(600):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(4)))
        digest.update(obs["frames"].tobytes())
        digest.update(obs["emotion"].tobytes())
        digest.update(repr((reward, terminated, truncated, env.human.xy, env.robot.head_yaw)).encode())
        if terminated or truncated:
            env.reset()
    assert digest.hexdigest()[:16] == "75469355d623c772"  # computed with the code of be26549


@pytest.mark.parametrize(
    ("style", "placement", "steps", "expected"),
    [
        ("flat", "fixed", 400, {"4749c8b2d86857e8"}),
        ("flat", "random", 400, {"20258d11bf4b23e5"}),
        ("randomized", "fixed", 400, {"8040fcc572161606"}),
        ("randomized", "random", 400, {"e4a96b5495852835"}),
        ("heldout", "fixed", 150, {"a5098fb782a3e6fc", "d41187429fda9609"}),
        ("heldout", "random", 150, {"d33eb3f959190006", "e7f303c3cb7f0a80"}),
    ],
)
def test_every_style_replays_bit_for_bit_what_the_code_before_the_speed_ups_gave(
        style: str, placement: str, steps: int, expected: set[str]) -> None:
    """The simulator's speed-ups of 2026-12-16 (cached bearings and neck step, frames resized in place,
    ...) promise not to change a pixel or a float: frames, labels, rewards and every info field of
    random play digest to what the code of ebe1514, before them, gave. The held-out style's float steps
    (photo compositing, exposure) round differently on different CPUs: its two digests are ebe1514's on
    an Intel Xeon with AVX-512 and on an AMD EPYC without it, where the flat and randomized ones agree."""
    digest = hashlib.sha256()
    env = SocialEnv(SimConfig(camera_style=style, robot_placement=placement))
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(4)))
        digest.update(obs["frames"].tobytes())
        digest.update(obs["emotion"].tobytes())
        digest.update(repr((reward, terminated, truncated, sorted(info.items()))).encode())
        if terminated or truncated:
            env.reset()
    assert digest.hexdigest()[:16] in expected


def test_only_a_taken_handshake_ends_an_episode() -> None:
    from socialdqn_common.reward import is_terminal

    assert is_terminal("handshake", True)
    assert not is_terminal("handshake", False)
    assert not any(is_terminal(action, True) for action in ("wait", "look", "wave"))
