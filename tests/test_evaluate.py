"""The evaluation protocol and the report's statistics."""

from __future__ import annotations

import numpy as np
import pytest
from sim_human.config import SimConfig
from sim_human.reward import RewardTable
from socialdqn_agent.evaluate import random_policy, run_protocol
from socialdqn_agent.report import moving_stats


def test_protocol_counts_events_and_reports_returns_with_and_without_timeouts() -> None:
    result = run_protocol("random", random_policy(np.random.default_rng(0)), SimConfig(), RewardTable(),
                          runs=2, steps=60, progress=False)
    assert result["runs"] == 2 and result["steps_per_run"] == 60 and len(result["returns"]) == 2
    assert result["handshake_success"] + result["handshake_fail"] == result["actions"]["handshake"]
    assert result["wave_success"] + result["wave_fail"] == result["actions"]["wave"]
    assert result["mean_return"] == pytest.approx(np.mean(result["returns"]))
    assert result["std_return"] == pytest.approx(np.std(result["returns"], ddof=1))
    timeouts = result["mean_return"] - result["mean_return_with_timeout"]
    assert timeouts >= 0 and timeouts == pytest.approx(round(timeouts * 2) / 2)  # whole -1 penalties per run
    assert result["episodes"] >= 2 * 60 // 25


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
