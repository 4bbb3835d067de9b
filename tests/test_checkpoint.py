"""Checkpoints are loaded weights-only: a file that would run code is refused, and ours need nothing else."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch
from socialdqn_agent.checkpoint import (
    CHECKPOINT_NAME,
    FORMAT,
    VERSION,
    CheckpointError,
    load_checkpoint,
    numpy_rng_state,
    set_numpy_rng_state,
)
from socialdqn_agent.cli import main
from socialdqn_agent.config import build_config
from socialdqn_agent.train import start_run


class _RunsACommand:
    """What a hostile checkpoint carries: unpickling it calls ``os.system``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def test_a_checkpoint_that_carries_code_is_refused_and_the_code_never_runs(tmp_path: Path, capsys) -> None:
    marker = tmp_path / "ran"
    run = tmp_path / "run"
    run.mkdir()
    torch.save({"format": FORMAT, "version": VERSION, "model": _RunsACommand(marker)}, run / CHECKPOINT_NAME)
    with pytest.raises(CheckpointError, match=r"refused: it holds posix\.system"):
        load_checkpoint(run)
    assert main(["evaluate", str(run), "--runs", "1", "--steps", "1", "--no-progress"]) == 2
    assert "refused" in capsys.readouterr().err
    assert not marker.exists()


def test_a_training_checkpoint_holds_only_what_weights_only_loading_accepts(tmp_path: Path) -> None:
    config = build_config("fast", ["replay.capacity=50", "replay.min_size=8", "learner.batch_size=4",
                                   "env.max_steps=3"], episodes=1, seed=5, device="cpu")
    start_run(config, tmp_path).train(progress=False)
    assert torch.serialization.get_unsafe_globals_in_checkpoint(tmp_path / CHECKPOINT_NAME) == []
    assert load_checkpoint(tmp_path)["train_state"]["episode"] == 1


def test_numpy_rng_state_round_trips_as_plain_values() -> None:
    np.random.seed(11)
    np.random.standard_normal()  # leaves a cached gaussian in the state
    state = numpy_rng_state()
    assert isinstance(state[1], list) and all(type(v) is int for v in state[1][:3])
    expected = np.random.random(4)
    np.random.seed(0)
    set_numpy_rng_state(state)
    np.testing.assert_array_equal(np.random.random(4), expected)


def test_an_older_checkpoint_with_numpys_rng_array_still_loads_but_other_numpy_objects_do_not(tmp_path) -> None:
    """Runs made before weights-only loading kept np.random.get_state() (a uint32 array): still usable."""
    np.random.seed(3)
    state = np.random.get_state()
    torch.save({"format": FORMAT, "version": VERSION, "train_state": {"numpy_rng": state}}, tmp_path / "old.pt")
    loaded = load_checkpoint(tmp_path / "old.pt")["train_state"]["numpy_rng"]
    np.testing.assert_array_equal(loaded[1], state[1])
    expected = np.random.random(3)
    set_numpy_rng_state(loaded)
    np.testing.assert_array_equal(np.random.random(3), expected)
    torch.save({"format": FORMAT, "version": VERSION, "x": np.random.default_rng(0)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="refused: it holds numpy"):
        load_checkpoint(tmp_path / "other.pt")
