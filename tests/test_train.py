"""Training end to end at tiny scale: the run folder, the log, checkpoints and an exact resume."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import torch
import yaml
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint
from socialdqn_agent.config import build_config
from socialdqn_agent.train import Trainer, resume_run, start_run

TINY = ["replay.capacity=200", "replay.min_size=8", "learner.batch_size=4", "updates.every=step",
        "updates.interval=5", "env.max_steps=6", "checkpoint_every=2", "exploration.kind=linear_per_step",
        "exploration.decay=40"]


def tiny_config(episodes: int):
    return build_config("fast", TINY, episodes=episodes, seed=3, device="cpu")


def rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "train_log.csv", newline="") as handle:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(handle)]


def test_config_is_written_before_training(tmp_path: Path) -> None:
    start_run(tiny_config(2), tmp_path)
    written = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert written["seed"] == 3 and written["episodes"] == 2 and "git_commit" in written
    assert not (tmp_path / "train_log.csv").exists()


def test_training_writes_log_and_checkpoint(tmp_path: Path) -> None:
    trainer = start_run(tiny_config(4), tmp_path)
    trainer.train(progress=False)
    log = rows(tmp_path)
    assert [int(r["episode"]) for r in log] == [1, 2, 3, 4]
    assert all(int(r["steps"]) <= 6 for r in log)
    assert int(log[-1]["updates"]) > 0
    data = load_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert data["train_state"]["episode"] == 4 and data["network"]["social"] is True
    assert [p.name for p in tmp_path.glob("replay-*.pkl")] == [data["train_state"]["replay_file"]]
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("social", [True, False])
def test_resume_continues_exactly_where_a_killed_run_stopped(tmp_path: Path, social: bool) -> None:
    straight_dir, resumed_dir = tmp_path / "straight", tmp_path / "resumed"
    straight_dir.mkdir()
    resumed_dir.mkdir()
    config = build_config("fast", TINY + [f"social={str(social).lower()}"], episodes=6, seed=3, device="cpu")
    straight = start_run(config, straight_dir)
    straight.train(progress=False)

    first = start_run(build_config("fast", TINY + [f"social={str(social).lower()}"], episodes=6, seed=3,
                                   device="cpu"), resumed_dir)
    first.config.episodes = 4  # the run is "killed" after the checkpoint at episode 4 ...
    first.train(progress=False)
    with open(resumed_dir / "train_log.csv", "a") as handle:  # ... having logged an episode it never saved
        handle.write("5,1,0,neutral,0,0,0,,1,0,0,0,0,0,0,0,0,0\n")
    resumed: Trainer = resume_run(resumed_dir)
    assert resumed.episode == 4
    resumed.train(progress=False)

    assert rows(resumed_dir) == rows(straight_dir)
    a = load_checkpoint(straight_dir / CHECKPOINT_NAME)
    b = load_checkpoint(resumed_dir / CHECKPOINT_NAME)
    assert a["train_state"]["global_step"] == b["train_state"]["global_step"]
    for key, value in a["model"].items():
        torch.testing.assert_close(b["model"][key], value, msg=key)
