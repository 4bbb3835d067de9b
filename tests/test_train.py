"""Training end to end at tiny scale: the run folder, the log, checkpoints and an exact resume."""

from __future__ import annotations

import csv
import os
import pickle
import re
from pathlib import Path

import pytest
import torch
import yaml
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint
from socialdqn_agent.config import build_config
from socialdqn_agent.runs import REPLAY_PATTERN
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
    assert written["seed"] == 3 and written["episodes"] == 2 and re.fullmatch(r"[0-9a-f]{40}", written["git_commit"])
    assert (written["replay"]["capacity"], written["learner"]["batch_size"], written["env"]["max_steps"]) == (200, 4, 6)
    assert not (tmp_path / "train_log.csv").exists()


def test_training_writes_log_and_checkpoint(tmp_path: Path) -> None:
    trainer = start_run(tiny_config(4), tmp_path)
    trainer.train(progress=False)
    log = rows(tmp_path)
    assert [int(r["episode"]) for r in log] == [1, 2, 3, 4]
    global_step = 0
    for row in log:
        steps = int(row["steps"])
        global_step += steps
        assert int(row["global_step"]) == global_step
        if row["terminated"] == "1":  # ended by a touched handshake, the episode's only success
            assert steps <= 6 and row["handshake_success"] == "1"
        else:
            assert steps == 6 and row["handshake_success"] == "0"  # truncated at env.max_steps
        # one update every 5th step once 8 transitions are stored: steps 10, 15, 20, ...
        assert int(row["updates"]) == max(0, global_step // 5 - 1)
    assert int(log[-1]["updates"]) > 0
    data = load_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert data["train_state"]["episode"] == 4 and data["network"]["social"] is True
    assert [p.name for p in tmp_path.glob("replay-*")] == [data["train_state"]["replay_file"]]
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize(("social", "storage"), [(True, "lz4"), (False, "lz4"), (True, "ram"), (True, "memmap")])
def test_resume_continues_exactly_where_a_killed_run_stopped(tmp_path: Path, social: bool, storage: str) -> None:
    straight_dir, resumed_dir = tmp_path / "straight", tmp_path / "resumed"
    straight_dir.mkdir()
    resumed_dir.mkdir()
    overrides = TINY + [f"social={str(social).lower()}", f"replay.storage={storage}"]
    straight = start_run(build_config("fast", overrides, episodes=6, seed=3, device="cpu"), straight_dir)
    straight.train(progress=False)

    first = start_run(build_config("fast", overrides, episodes=6, seed=3, device="cpu"), resumed_dir)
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


def test_memmap_run_keeps_one_frames_snapshot_beside_its_replay(tmp_path: Path) -> None:
    trainer = start_run(build_config("fast", TINY + ["replay.storage=memmap"], episodes=4, seed=3, device="cpu"),
                        tmp_path)
    trainer.train(progress=False)  # checkpoints at episodes 2 and 4: the older replay and snapshot go
    names = sorted(p.name for p in tmp_path.glob("replay*"))
    replay = REPLAY_PATTERN.format(episode=4)
    assert names[0] == replay and names[1].startswith(f"{replay}.") and names[1].endswith(".frames")
    assert names[2:] == ["replay.frames"]  # the live map


def test_resume_refuses_a_replay_file_that_would_run_code(tmp_path: Path) -> None:
    start_run(tiny_config(2), tmp_path).train(progress=False)
    marker = tmp_path / "code-ran"

    class Payload:
        def __reduce__(self) -> tuple:
            return os.mkdir, (str(marker),)

    replay_file = load_checkpoint(tmp_path / CHECKPOINT_NAME)["train_state"]["replay_file"]
    (tmp_path / replay_file).write_bytes(pickle.dumps({"capacity": 200, "frames": Payload()}))
    with pytest.raises(CheckpointError, match=f"cannot resume.*{replay_file} is not a readable replay file"):
        resume_run(tmp_path)
    assert not marker.exists()


def test_resume_refuses_a_run_whose_network_learned_from_other_frames(tmp_path: Path) -> None:
    """Its next checkpoint would otherwise relabel the network as learning from this build's frames."""
    start_run(tiny_config(4), tmp_path).train(progress=False)
    data = load_checkpoint(tmp_path / CHECKPOINT_NAME)
    data["network"]["preprocessing"] = "person-silhouette"
    torch.save(data, tmp_path / CHECKPOINT_NAME)
    with pytest.raises(CheckpointError, match="preprocessed as 'person-silhouette'"):
        resume_run(tmp_path)
