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
    load_network,
    network_meta,
    numpy_rng_state,
    recorded_config,
    save_checkpoint,
    set_numpy_rng_state,
)
from socialdqn_agent.cli import main
from socialdqn_agent.config import build_config
from socialdqn_agent.network import build_network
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


def _saved_network(path: Path, **header_changes) -> Path:
    """A social network's checkpoint whose header has ``header_changes`` (None drops the key)."""
    meta = {**network_meta(True, 4), **header_changes}
    meta = {key: value for key, value in meta.items() if value is not None}
    save_checkpoint(path, model_state=build_network(True, 4).state_dict(), meta=meta, config={"social": True})
    return path


def test_checkpoints_name_their_preprocessing_and_one_naming_another_is_refused(tmp_path: Path) -> None:
    assert network_meta(True, 4)["preprocessing"] == "grey-area-320x240-bilinear-198"
    _, meta = load_network(_saved_network(tmp_path / "now.pt"))
    assert meta["preprocessing"] == "grey-area-320x240-bilinear-198"
    # written before checkpoints named it: they all used the only preprocessing there was
    load_network(_saved_network(tmp_path / "old.pt", preprocessing=None))
    with pytest.raises(CheckpointError, match=r"preprocessed as 'person-silhouette'; this build computes "
                                              r"'grey-area-320x240-bilinear-198'"):
        load_network(_saved_network(tmp_path / "other.pt", preprocessing="person-silhouette"))


def test_a_checkpoint_without_a_network_header_weights_or_config_is_refused_with_the_reason(tmp_path: Path) -> None:
    torch.save({"format": FORMAT, "version": VERSION, "model": {}}, tmp_path / "headless.pt")
    with pytest.raises(CheckpointError, match="no network header or no weights"):
        load_network(tmp_path / "headless.pt")
    torch.save({"format": FORMAT, "version": VERSION, "network": network_meta(True, 4)}, tmp_path / "empty.pt")
    with pytest.raises(CheckpointError, match="no network header or no weights"):
        load_network(tmp_path / "empty.pt")
    with pytest.raises(CheckpointError, match="no network header or no weights"):  # a header that names no kind
        load_network(_saved_network(tmp_path / "kindless.pt", social=None))
    data = load_checkpoint(_saved_network(tmp_path / "ok.pt"))
    assert recorded_config(data, "ok.pt") == {"social": True}
    del data["config"]
    with pytest.raises(CheckpointError, match="ok.pt records no training config"):
        recorded_config(data, "ok.pt")
