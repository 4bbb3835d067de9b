"""The ``socialdqn`` command: train -> evaluate -> report on a tiny run, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from socialdqn_agent.checkpoint import CheckpointError, load_network, save_checkpoint
from socialdqn_agent.cli import main

METRIC_KEYS = {"mean_return", "std_return", "runs", "steps_per_run", "handshake_success", "handshake_fail",
               "wave_success", "wave_fail"}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("runs")
    code = main(["train", "--preset", "fast", "--episodes", "2", "--seed", "1", "--runs-dir", str(root),
                 "--no-progress", "--device", "cpu", "--set", "env.max_steps=5", "--set", "replay.min_size=32",
                 "--set", "replay.capacity=100"])
    assert code == 0
    return (root / "latest").resolve()


def test_train_prints_parameter_count_and_links_latest(run_dir: Path, capsys: pytest.CaptureFixture) -> None:
    assert (run_dir.parent / "latest").is_symlink()
    for name in ("config.yaml", "train_log.csv", "checkpoint.pt"):
        assert (run_dir / name).is_file(), name


def test_evaluate_writes_metrics_for_both_policies(run_dir: Path) -> None:
    assert main(["evaluate", str(run_dir), "--runs", "2", "--steps", "15", "--no-progress"]) == 0
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for policy in ("greedy", "random"):
        assert set(metrics[policy]) >= METRIC_KEYS
        assert metrics[policy]["runs"] == 2 and metrics[policy]["steps_per_run"] == 15
        assert len(metrics[policy]["returns"]) == 2
        assert sum(metrics[policy]["actions"].values()) == 30


def test_report_writes_the_paper_figures(run_dir: Path) -> None:
    main(["evaluate", str(run_dir), "--runs", "2", "--steps", "5", "--no-progress"])
    assert main(["report", str(run_dir)]) == 0
    names = {p.name for p in (run_dir / "plots").glob("*.png")}
    assert names == {"fig7a_return.png", "fig7b_return_per_group.png", "fig8_actions_per_group.png",
                     "fig9_greedy_vs_random.png"}


def test_parameter_count_is_printed(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    main(["train", "--preset", "fast", "--episodes", "1", "--runs-dir", str(tmp_path), "--no-progress",
          "--device", "cpu", "--set", "env.max_steps=2", "--set", "replay.min_size=32"])
    assert "552,020 parameters" in capsys.readouterr().out


def test_unusable_checkpoints_fail_with_a_reason(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    assert main(["evaluate", str(garbage)]) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "missing")]) == 2

    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {}}, foreign)
    with pytest.raises(CheckpointError, match="not a SocialDQN checkpoint"):
        load_network(foreign)

    mismatched = tmp_path / "mismatched.pt"
    save_checkpoint(mismatched, model_state={"fc1.0.weight": torch.zeros(3, 3)},
                    meta={"social": True, "num_emotions": 4, "frames": 8, "frame_size": 198})
    with pytest.raises(CheckpointError, match="do not match the network"):
        load_network(mismatched)
    with pytest.raises(CheckpointError, match="emotion classes"):
        load_network(mismatched, expect_emotions=8)


def test_bad_config_fails_before_training(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["train", "--preset", "fast", "--runs-dir", str(tmp_path), "--set", "learner.loss=l1"]) == 2
    assert "loss" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
