"""The ``socialdqn`` command: train -> evaluate -> report on a tiny run, and clear errors."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch
from socialdqn_agent.checkpoint import CheckpointError, load_network, save_checkpoint
from socialdqn_agent.cli import main

METRIC_KEYS = {"mean_return", "std_return", "runs", "steps_per_run", "handshake_success", "handshake_fail",
               "wave_success", "wave_fail"}


@dataclass
class Run:
    folder: Path
    printed: str


def run_main(argv: list[str]) -> tuple[int, str]:
    """``main(argv)``'s return code and what it printed (for module fixtures, where capsys cannot go)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    root = tmp_path_factory.mktemp("runs")
    code, printed = run_main(["train", "--preset", "fast", "--episodes", "2", "--seed", "1", "--runs-dir", str(root),
                              "--no-progress", "--device", "cpu", "--set", "env.max_steps=5", "--set",
                              "replay.min_size=32", "--set", "replay.capacity=100"])
    assert code == 0, printed
    folders = [p for p in root.iterdir() if not p.is_symlink()]
    assert len(folders) == 1
    return Run(folders[0], printed)


def test_train_prints_the_run_the_network_and_the_checkpoint_and_links_latest(run: Run) -> None:
    assert (run.folder.parent / "latest").resolve() == run.folder.resolve()
    for name in ("config.yaml", "train_log.csv", "checkpoint.pt"):
        assert (run.folder / name).is_file(), name
    assert run.printed.splitlines() == [
        f"run folder: {run.folder}",
        "network: SocialDQN, 552,020 parameters (4 emotion classes), device cpu",
        f"checkpoint: {run.folder / 'checkpoint.pt'}",
    ]


def test_no_social_trains_the_image_only_network(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """The reference's image_classifier path: 74,704 conv + 410,884 head parameters."""
    assert main(["train", "--preset", "fast", "--episodes", "1", "--runs-dir", str(tmp_path), "--no-progress",
                 "--device", "cpu", "--no-social", "--set", "env.max_steps=2", "--set", "replay.min_size=32"]) == 0
    assert "network: ImageOnlyDQN, 485,588 parameters (4 emotion classes)" in capsys.readouterr().out


def test_evaluate_writes_and_prints_metrics_for_both_policies(run: Run, capsys: pytest.CaptureFixture) -> None:
    assert main(["evaluate", str(run.folder), "--runs", "2", "--steps", "15", "--no-progress"]) == 0
    printed = capsys.readouterr().out.splitlines()
    metrics = json.loads((run.folder / "metrics.json").read_text())
    for line, policy in zip(printed[:2], ("greedy", "random"), strict=True):
        result = metrics[policy]
        assert set(result) >= METRIC_KEYS
        assert result["runs"] == 2 and result["steps_per_run"] == 15 and len(result["returns"]) == 2
        assert sum(result["actions"].values()) == 30
        assert line == (f"{policy:>6}: {result['mean_return']:+.2f} +- {result['std_return']:.2f} "
                        f"(with time-outs {result['mean_return_with_timeout']:+.2f}); handshakes "
                        f"{result['handshake_success']} ok / {result['handshake_fail']} failed; waves "
                        f"{result['wave_success']} ok / {result['wave_fail']} failed")
    gap = metrics["greedy"]["mean_return"] - metrics["random"]["mean_return"]
    assert printed[2] == f"greedy {'beats' if gap > 0 else 'does NOT beat'} random by {gap:+.2f} per run"
    assert printed[3:] == [f"metrics: {run.folder / 'metrics.json'}"]


def test_results_of_other_protocols_are_not_compared(run: Run, capsys: pytest.CaptureFixture) -> None:
    """Random kept from a call of 2 x 15 steps, greedy now with 2 x 5: their gap measured nothing."""
    assert main(["evaluate", str(run.folder), "--runs", "2", "--steps", "15", "--no-progress"]) == 0
    capsys.readouterr()
    for options in (["--steps", "5"], ["--steps", "15", "--seed", "3"]):
        assert main(["evaluate", str(run.folder), "--policy", "greedy", "--runs", "2", *options,
                     "--no-progress"]) == 0
        printed = capsys.readouterr().out
        assert "greedy and random are on record from other protocols (runs, steps, seed): not compared" in printed
        assert "beats random" not in printed
    metrics = json.loads((run.folder / "metrics.json").read_text())
    assert (metrics["greedy"]["seed"], metrics["random"]["seed"]) == (3, 0)


def test_report_writes_and_prints_the_paper_figures(run: Run, capsys: pytest.CaptureFixture) -> None:
    assert main(["evaluate", str(run.folder), "--runs", "2", "--steps", "5", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["report", str(run.folder)]) == 0
    names = {"fig7a_return.png", "fig7b_return_per_group.png", "fig8_actions_per_group.png",
             "fig9_greedy_vs_random.png"}
    assert {p.name for p in (run.folder / "plots").glob("*.png")} == names
    assert sorted(capsys.readouterr().out.splitlines()) == sorted(str(run.folder / "plots" / n) for n in names)


def test_unusable_checkpoints_fail_with_a_reason(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    assert main(["evaluate", str(garbage)]) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "missing")]) == 2
    assert capsys.readouterr().err == f"socialdqn evaluate: error: no checkpoint at {tmp_path / 'missing'}\n"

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


def test_resume_refuses_the_options_it_would_ignore(run: Run, capsys: pytest.CaptureFixture) -> None:
    """A resumed run goes on with its recorded config: --episodes 2000 must not exit 0 having trained 2."""
    before = (run.folder / "config.yaml").read_text()
    for extra in (["--episodes", "2000"], ["--preset", "paper"], ["--seed", "3"], ["--seed", "0"], ["--device", "cpu"],
                  ["--set", "learner.lr=1e-4"], ["--no-social"], ["--runs-dir", "elsewhere"]):
        assert main(["train", "--resume", str(run.folder), "--no-progress", *extra]) == 2, extra
        assert f"no {extra[0]}" in capsys.readouterr().err
    assert (run.folder / "config.yaml").read_text() == before
