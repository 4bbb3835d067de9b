"""The evaluation protocol and the report's statistics."""

from __future__ import annotations

import numpy as np
import pytest
from sim_human.config import SimConfig
from sim_human.reward import RewardTable
from sim_human.robot import ACTIONS
from socialdqn_agent.evaluate import random_policy, run_protocol
from socialdqn_agent.report import moving_stats


def wait_then_wave(steps: int):
    """Wait for the first run's ``steps`` steps, then wave: a protocol whose returns are known by hand."""
    calls = []

    def act(obs: dict) -> int:
        calls.append(1)
        return ACTIONS.index("wait" if len(calls) <= steps else "wave")

    return act


def test_protocol_returns_with_and_without_timeouts_by_hand() -> None:
    """Two runs of 60 steps (episodes of 25): run 1 waits (+0.5 each), run 2 waves (-0.1 each, gaze or not).

    Returns without the time-out: 60 * 0.5 = 30 and 60 * -0.1 = -6; mean 12, std sqrt(18^2 + 18^2) = 18 sqrt 2.
    Each run times out twice (steps 25 and 50; 51-60 never end): with the -1 penalties 28 and -8, mean 10.
    """
    rewards = RewardTable(neutral=0.5, eg_success=-0.1, eg_fail=-0.1)
    result = run_protocol("scripted", wait_then_wave(60), SimConfig(), rewards, runs=2, steps=60, progress=False)
    assert (result["runs"], result["steps_per_run"], result["episodes"]) == (2, 60, 4)
    assert result["returns"] == [30.0, -6.0]
    assert result["mean_return"] == pytest.approx(12.0)
    assert result["std_return"] == pytest.approx(18 * 2 ** 0.5)
    assert result["mean_return_with_timeout"] == pytest.approx(10.0)
    assert result["std_return_with_timeout"] == pytest.approx(18 * 2 ** 0.5)
    assert result["actions"] == {"wait": 60, "look": 0, "wave": 60, "handshake": 0}
    assert (result["handshake_success"], result["handshake_fail"]) == (0, 0)
    # every wave earns the same reward, so only the gaze events can tell successes from failures
    assert result["wave_success"] + result["wave_fail"] == 60
    assert 0 < result["wave_success"] < 60


def test_random_protocol_counts_every_handshake_and_wave() -> None:
    result = run_protocol("random", random_policy(np.random.default_rng(0)), SimConfig(), RewardTable(),
                          runs=2, steps=60, progress=False)
    assert sum(result["actions"].values()) == 120
    assert result["handshake_success"] + result["handshake_fail"] == result["actions"]["handshake"]
    assert result["wave_success"] + result["wave_fail"] == result["actions"]["wave"]


def test_protocol_is_reproducible() -> None:
    def run() -> dict:
        return run_protocol("random", random_policy(np.random.default_rng(5)), SimConfig(), RewardTable(),
                            runs=1, steps=40, progress=False)

    assert run() == run()


def test_moving_stats_matches_a_direct_computation() -> None:
    values = np.random.default_rng(0).normal(size=50)
    mean, std = moving_stats(values, 10)
    for i in (0, 5, 9, 30, 49):
        window = values[max(0, i - 9): i + 1]
        assert mean[i] == pytest.approx(window.mean())
        assert std[i] == pytest.approx(window.std(), abs=1e-9)


def test_moving_stats_by_hand() -> None:
    """Window 2 over 1, 2, 3, 4, 10: means 1, 1.5, 2.5, 3.5, 7; population stds 0, 0.5, 0.5, 0.5, 3."""
    mean, std = moving_stats(np.array([1.0, 2.0, 3.0, 4.0, 10.0]), 2)
    np.testing.assert_allclose(mean, [1.0, 1.5, 2.5, 3.5, 7.0])
    np.testing.assert_allclose(std, [0.0, 0.5, 0.5, 0.5, 3.0], atol=1e-12)
