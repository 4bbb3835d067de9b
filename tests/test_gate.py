"""The --min-return gate: a failed draw trained again with the next seed, every try kept and recorded."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from socialdqn_agent.checkpoint import load_checkpoint
from socialdqn_agent.cli import main
from socialdqn_agent.gate import GATE_EVAL_SEED, Gate, run_gated
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.runs import GATE_NAME, METRICS_NAME

TINY_TRAIN = ["train", "--preset", "fast", "--episodes", "4", "--no-progress", "--device", "cpu",
              *(f"--set={item}" for item in ["env.max_steps=10", "replay.min_size=32", "replay.capacity=100",
                                             "evaluation.runs=1", "evaluation.steps=20"])]


def folders_scoring(root: Path, scores: dict[int, float]):
    """A ``train(seed)`` that makes an empty run folder per seed, and a ``score`` that reads its seed's score:
    the loop is tested on its own here, real training below."""
    trained: list[int] = []

    def train(seed: int) -> Path:
        trained.append(seed)
        folder = root / f"seed{seed}"
        folder.mkdir(parents=True)
        return folder

    return trained, train, lambda folder: scores[int(folder.name.removeprefix("seed"))]


def test_the_first_try_at_or_above_the_floor_is_kept_and_no_further_seed_is_trained(tmp_path: Path) -> None:
    trained, train, score = folders_scoring(tmp_path, {5: 3.0, 6: 8.0, 7: 12.0})
    lines: list[str] = []
    kept = run_gated(train, score, 5, Gate(8.0, 3), log=lines.append)
    assert trained == [5, 6]  # 8.0 is at the floor: it passes, and seed 7 never runs
    assert (kept.seed, kept.greedy_return, kept.run_dir) == (6, 8.0, tmp_path / "seed6")
    assert (tmp_path / "latest").resolve() == tmp_path / "seed6"
    assert lines == ["gate: seed 5 scores +3.00 greedy in its own style, under +8.00",
                     "gate: seed 6 scores +8.00 greedy in its own style, at or above +8.00"]
    for seed in (5, 6):
        record = json.loads((tmp_path / f"seed{seed}" / GATE_NAME).read_text())
        assert record["this"] == str(tmp_path / f"seed{seed}") and record["kept"] == str(tmp_path / "seed6")
        assert [(a["seed"], a["greedy_return"]) for a in record["attempts"]] == [(5, 3.0), (6, 8.0)]
        assert (record["min_return"], record["tries"]) == (8.0, 3)


def test_without_a_passing_try_the_best_is_kept_with_a_warning(tmp_path: Path) -> None:
    trained, train, score = folders_scoring(tmp_path, {0: 1.0, 1: 4.5, 2: 4.5})
    lines: list[str] = []
    kept = run_gated(train, score, 0, Gate(8.0, 3), log=lines.append)
    assert trained == [0, 1, 2]
    assert kept.seed == 1  # the earlier of two equal bests
    assert (tmp_path / "latest").resolve() == tmp_path / "seed1"
    assert lines[-1] == "gate: WARNING: no try of 3 reached +8.00; keeping the best, seed 1 (+4.50)"


def test_a_gate_needs_at_least_one_try() -> None:
    with pytest.raises(ConfigError, match="--tries must be >= 1"):
        Gate(8.0, 0)


def test_train_tries_the_next_seed_and_its_second_try_is_that_seeds_plain_run(tmp_path: Path, capsys) -> None:
    threads = torch.get_num_threads()
    gated = tmp_path / "gated"
    assert main([*TINY_TRAIN, "--runs-dir", str(gated), "--seed", "3", "--min-return", "1000"]) == 0
    out = capsys.readouterr().out
    folders = sorted(path for path in gated.iterdir() if not path.is_symlink())
    assert len(folders) == 3  # --tries defaults to 3
    record = json.loads((folders[0] / GATE_NAME).read_text())
    assert [a["seed"] for a in record["attempts"]] == [3, 4, 5]
    for folder, attempt in zip(folders, record["attempts"], strict=True):
        assert attempt["run_dir"] == str(folder.resolve())
        assert not (folder / METRICS_NAME).exists()  # the gate's score is not what `socialdqn evaluate` reports
        # the score is the paper's protocol with the run's settings, on the gate's own evaluation episodes
        assert main(["evaluate", str(folder), "--policy", "greedy", "--seed", str(GATE_EVAL_SEED),
                     "--no-progress"]) == 0
        greedy = json.loads((folder / METRICS_NAME).read_text())["greedy"]
        assert (greedy["runs"], greedy["steps_per_run"], greedy["style"]) == (1, 20, "randomized")
        assert greedy["mean_return"] == attempt["greedy_return"]
    best = max(record["attempts"], key=lambda a: a["greedy_return"])
    assert (gated / "latest").resolve() == Path(best["run_dir"]) and f"kept: {best['run_dir']}" in out
    assert "WARNING: no try of 3 reached +1000.00" in out
    plain = tmp_path / "plain"
    assert main([*TINY_TRAIN, "--runs-dir", str(plain), "--seed", "4"]) == 0
    first, retried = (load_checkpoint(folder) for folder in folders[:2])
    alone = load_checkpoint(plain / "latest")
    assert retried["learner"]["learn_calls"] == 3  # steps 32, 36, 40: the equality covers seeded updates too
    assert all(torch.equal(retried["model"][key], alone["model"][key]) for key in alone["model"])
    assert any(not torch.equal(first["model"][key], alone["model"][key]) for key in alone["model"])
    assert torch.get_num_threads() == threads  # the gate's evaluation (one thread) gave the process its own back


def test_a_gate_that_the_first_try_passes_trains_once(tmp_path: Path) -> None:
    assert main([*TINY_TRAIN, "--runs-dir", str(tmp_path), "--min-return", "-1000"]) == 0
    folders = [path for path in tmp_path.iterdir() if not path.is_symlink()]
    assert len(folders) == 1
    assert json.loads((folders[0] / GATE_NAME).read_text())["kept"] == str(folders[0].resolve())


@pytest.mark.parametrize(("extra", "message"), [
    (["--tries", "2"], "--tries goes with --min-return"),
    (["--min-return", "8", "--resume", "somewhere"], "--resume continues one run: no --min-return"),
])
def test_the_gate_is_refused_where_it_means_nothing(tmp_path: Path, capsys, extra: list[str], message: str) -> None:
    assert main(["train", "--runs-dir", str(tmp_path), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_a_gate_killed_during_a_retry_keeps_the_verdicts_so_far(tmp_path: Path) -> None:
    trained, train, score = folders_scoring(tmp_path, {0: 1.0})

    def killed_on_the_second(seed: int) -> Path:
        if seed == 1:
            raise KeyboardInterrupt
        return train(seed)

    with pytest.raises(KeyboardInterrupt):
        run_gated(killed_on_the_second, score, 0, Gate(8.0, 3), log=lambda line: None)
    record = json.loads((tmp_path / "seed0" / GATE_NAME).read_text())
    assert record["kept"] is None and [(a["seed"], a["greedy_return"]) for a in record["attempts"]] == [(0, 1.0)]
