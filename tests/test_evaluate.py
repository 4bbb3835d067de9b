"""The evaluation protocol and the report's statistics."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from sim_human.config import SimConfig
from socialdqn_agent.cli import main
from socialdqn_agent.evaluate import (
    emotion_only,
    emotion_only_actions,
    emotion_only_policy,
    random_policy,
    run_protocol,
)
from socialdqn_agent.report import moving_stats
from socialdqn_agent.runs import metrics_name
from socialdqn_common.actions import ACTIONS
from socialdqn_common.reward import RewardTable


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


def test_each_step_is_counted_under_the_emotion_class_it_was_chosen_on() -> None:
    """wait_then_wave's rewards are known in every class: wait +0.5, wave -0.1 (gaze or not)."""
    rewards = RewardTable(neutral=0.5, eg_success=-0.1, eg_fail=-0.1)
    result = run_protocol("scripted", wait_then_wave(60), SimConfig(), rewards, runs=2, steps=60, progress=False)
    table = result["by_emotion"]
    assert list(table) == ["no_face", "neutral", "positive", "negative"]
    assert {a: sum(row["actions"][a] for row in table.values()) for a in ACTIONS} == result["actions"]
    for row in table.values():
        assert row["mean_reward"] == {"wait": 0.5 if row["actions"]["wait"] else None, "look": None,
                                      "wave": -0.1 if row["actions"]["wave"] else None, "handshake": None}


def test_emotion_only_takes_the_best_mean_per_class_by_hand() -> None:
    """no_face: wait and look tie at 0 -> wait (the earlier); neutral: wait 0.5; positive: handshake 1.0;
    negative, never met: the best pooled mean, handshake (1 x -0.2 + 2 x 0.4 + 4 x 1.0) / 7 = 0.66
    over wait (2 x 0 + 1 x 0.5) / 3 = 0.17."""
    def row(counts: tuple[int, ...], means: tuple[float | None, ...]) -> dict:
        return {"actions": dict(zip(ACTIONS, counts, strict=True)),
                "mean_reward": dict(zip(ACTIONS, means, strict=True))}

    table = {"no_face": row((2, 2, 0, 1), (0.0, 0.0, None, -0.2)),
             "neutral": row((1, 1, 2, 2), (0.5, 0.0, -0.1, 0.4)),
             "positive": row((0, 0, 2, 4), (None, None, 0.0, 1.0)),
             "negative": row((0, 0, 0, 0), (None, None, None, None))}
    actions = emotion_only_actions(table)
    assert actions == {"no_face": "wait", "neutral": "wait", "positive": "handshake", "negative": "handshake"}
    act = emotion_only_policy(actions, 4)
    assert [act({"emotion": np.eye(4, dtype=np.float32)[i]}) for i in range(4)] == [0, 0, 3, 3]


def test_emotion_only_scores_the_same_in_every_style() -> None:
    """It never looks at the frames and every style runs the same world: identical results but the style."""
    results = []
    for style in ("flat", "heldout"):
        config = SimConfig(camera_style=style)
        act, extra = emotion_only(config, RewardTable(), runs=1, steps=40)
        results.append({**run_protocol("emotion-only", act, config, RewardTable(), runs=1, steps=40,
                                       progress=False), **extra})
    flat, heldout = results
    assert (flat.pop("style"), heldout.pop("style")) == ("flat", "heldout")
    assert flat == heldout


def test_evaluate_in_another_style_keeps_the_training_style_results(checkpoint: Path, tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture) -> None:
    """``--style heldout`` writes metrics-heldout.json; metrics.json (the run's own style) stays as it was.

    The random policy ignores the frames, so its returns match across styles under the same seeds.
    """
    assert (metrics_name("flat", "flat"), metrics_name("heldout", "flat")) == ("metrics.json", "metrics-heldout.json")
    run = tmp_path / "run"
    run.mkdir()
    for name in ("checkpoint.pt", "config.yaml"):
        shutil.copy(checkpoint / name, run / name)
    assert main(["evaluate", str(run), "--policy", "random", "--runs", "1", "--steps", "30", "--no-progress"]) == 0
    trained = (run / "metrics.json").read_text()
    capsys.readouterr()
    assert main(["evaluate", str(run), "--style", "heldout", "--policy", "random", "--policy", "emotion-only",
                 "--runs", "1", "--steps", "30", "--no-progress"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "style: heldout (trained in randomized); results in metrics-heldout.json"  # make run's
    assert printed[-1] == f"metrics: {run / 'metrics-heldout.json'}"
    assert printed[-2].startswith("share kept: needs greedy and random results of one protocol (runs, steps, seed) "
                                  "in both styles")
    assert (run / "metrics.json").read_text() == trained
    heldout = json.loads((run / "metrics-heldout.json").read_text())
    own = json.loads(trained)
    assert set(heldout) == {"random", "emotion-only"} and set(own) == {"random"}
    assert heldout["random"]["style"] == "heldout" and own["random"]["style"] == "randomized"
    assert heldout["random"]["returns"] == own["random"]["returns"]
    assert set(heldout["emotion-only"]["emotion_actions"]) == {"no_face", "neutral", "positive", "negative"}
    assert main(["report", str(run)]) == 0  # the report still reads the training style's metrics.json
    for style in ("randomized", "heldout"):  # greedy and random in both styles: the share kept is printed held-out
        capsys.readouterr()  # (200 steps, where random falls clearly under a barely trained greedy policy)
        assert main(["evaluate", str(run), "--style", style, "--policy", "greedy", "--policy", "random", "--runs",
                     "1", "--steps", "200", "--no-progress"]) == 0
    (own_greedy, own_random), (greedy, random) = (
        (metrics["greedy"]["mean_return"], metrics["random"]["mean_return"])
        for metrics in (json.loads((run / name).read_text()) for name in ("metrics.json", "metrics-heldout.json")))
    assert own_greedy > own_random, "the check below needs an advantage to keep"
    kept = (greedy - random) / (own_greedy - own_random)
    assert capsys.readouterr().out.splitlines()[-2] == (
        f"keeps {kept:.0%} of its randomized style's advantage over random ({own_greedy:+.2f} greedy, "
        f"{own_random:+.2f})")


def test_evaluate_acts_with_one_torch_thread_unless_told_and_gives_the_caller_its_own_back(
        checkpoint: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import socialdqn_agent.evaluate as evaluate

    acting_threads = []

    def counting(*args, **kwargs):  # the real protocol, with the thread count it ran under noted
        acting_threads.append(torch.get_num_threads())
        return run_protocol(*args, **kwargs)

    monkeypatch.setattr(evaluate, "run_protocol", counting)
    before = torch.get_num_threads()
    run = tmp_path / "run"
    run.mkdir()
    for name in ("checkpoint.pt", "config.yaml"):
        shutil.copy(checkpoint / name, run / name)
    try:
        torch.set_num_threads(2)
        assert main(["evaluate", str(run), "--policy", "greedy", "--runs", "1", "--steps", "5", "--no-progress"]) == 0
        torch.set_num_threads(3)
        assert main(["evaluate", str(run), "--policy", "greedy", "--runs", "1", "--steps", "5", "--threads", "2",
                     "--no-progress"]) == 0
        assert acting_threads == [1, 2]
        assert torch.get_num_threads() == 3  # e.g. a gated training goes on with its own threads
    finally:
        torch.set_num_threads(before)
