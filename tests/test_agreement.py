"""socialdqn agreement: the run's and the emotion-only floor's decisions against a reference on one state."""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from sim_human.env import SocialEnv
from socialdqn_agent.agreement import decision_agreement, reference_of
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, network_meta, save_checkpoint
from socialdqn_agent.cli import main
from socialdqn_agent.config import build_config
from socialdqn_agent.evaluate import EVAL_SEED_OFFSET, evaluate_policies, load_target
from socialdqn_agent.network import build_network
from socialdqn_agent.presets import ConfigError
from socialdqn_common.actions import ACTIONS

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import agreement_table  # noqa: E402

WORLD = ["env.room_scale=0.7"]


def fixed_action_run(folder: Path, action: int, style: str = "flat", overrides: tuple[str, ...] = (),
                     raw: dict[str, object] | None = None) -> Path:
    """A run whose greedy policy always chooses ``action``: zero last-layer weights, that action's bias highest."""
    torch.manual_seed(5)
    network = build_network(True, 4)
    with torch.no_grad():
        network.classifier[0].weight.zero_()
        network.classifier[0].bias.copy_(torch.eye(len(ACTIONS))[action])
    config = build_config("fast", [f"env.camera_style={style}", *WORLD, *overrides]).raw
    folder.mkdir(parents=True)
    save_checkpoint(folder / CHECKPOINT_NAME, model_state=network.state_dict(), meta=network_meta(True, 4),
                    config={**config, **(raw or {})})
    return folder


def target(folder: Path, style: str | None = None):
    return load_target(folder, style, device="cpu")


def test_each_state_is_judged_against_the_references_choice_and_so_is_the_emotion_only_floor(tmp_path: Path) -> None:
    run = target(fixed_action_run(tmp_path / "run", 3, "randomized"))
    same = decision_agreement(run, reference_of(run, fixed_action_run(tmp_path / "handshake", 3)), runs=2, steps=30,
                              progress=False)
    assert (same["states"], same["agreement"], same["style"], same["reference_style"]) == (60, 1.0, "randomized",
                                                                                           "flat")
    assert same["pairs"]["counts"] == [[0] * 4] * 3 + [[0, 0, 0, 60]]  # every state: handshake, handshake
    # the states are the evaluation protocol's: the same return as socialdqn evaluate gives
    assert same["mean_return"] == evaluate_policies(run, ["greedy"], 2, 30, progress=False)["greedy"]["mean_return"]
    floor_agreed = set()
    for reference_action in (0, 2):  # against a run that always shakes hands
        other = decision_agreement(run, reference_of(run, fixed_action_run(tmp_path / f"ref{reference_action}",
                                                                           reference_action)),
                                   runs=2, steps=30, progress=False)
        assert other["agreement"] == 0.0
        assert other["pairs"]["counts"][reference_action] == [0, 0, 0, 60]
        # the floor agrees on exactly the classes whose fixed action is the reference's
        seen = {name: row for name, row in other["by_emotion"].items() if row["states"]}
        assert sum(row["states"] for row in seen.values()) == 60 and len(seen) >= 2
        for name, row in seen.items():
            agrees = other["emotion_actions"][name] == ACTIONS[reference_action]
            assert row["emotion_only_agreement"] == (1.0 if agrees else 0.0), name
            floor_agreed |= {name} if agrees else set()
        expected = sum(row["states"] for name, row in seen.items()
                       if other["emotion_actions"][name] == ACTIONS[reference_action])
        assert other["emotion_only_agreement"] == round(expected / 60, 4)
    assert floor_agreed  # some class's floor chose one of the two references' actions: the check can fail


class Recorder(torch.nn.Module):
    """A network that remembers the frames it was shown."""

    def __init__(self, network: torch.nn.Module) -> None:
        super().__init__()
        self.network, self.seen = network, []

    def forward(self, frames: torch.Tensor, emotion: torch.Tensor) -> torch.Tensor:
        self.seen.append(frames[0].cpu().numpy().copy())
        return self.network(frames, emotion)


def test_the_reference_sees_the_states_the_run_acts_on_in_its_own_style(tmp_path: Path) -> None:
    run = target(fixed_action_run(tmp_path / "run", 1, "randomized"), "heldout")  # shown the held-out style
    reference = reference_of(run, fixed_action_run(tmp_path / "reference", 3))
    recorder = Recorder(reference.network)
    decision_agreement(run, replace(reference, network=recorder), runs=2, steps=6, seed=4, progress=False)
    flat = SocialEnv(replace(run.env, camera_style="flat"))  # the same world, as the reference was trained on it
    expected = []
    for episode in range(2):
        obs, _ = flat.reset(seed=4 + EVAL_SEED_OFFSET + episode)  # the evaluation protocol's episodes
        for _ in range(6):
            expected.append(obs["frames"])
            obs, _, terminated, truncated, _ = flat.step(1)  # the run's action drives the world, not the reference's
            if terminated or truncated:
                obs, _ = flat.reset()
    assert len(recorder.seen) == 12 and all(np.array_equal(a, b) for a, b in zip(recorder.seen, expected, strict=True))


def test_a_reference_from_another_world_or_none_at_all_is_refused(tmp_path: Path, capsys) -> None:
    run = target(fixed_action_run(tmp_path / "run", 0, "randomized", overrides=("env.dr_noise_std=3.0",)))
    with pytest.raises(ConfigError, match=r"\(env.room_scale differ\)"):
        reference_of(run, fixed_action_run(tmp_path / "far", 0, overrides=("env.room_scale=1.0",)))
    # the randomized style's ranges draw only the run's picture when the reference sees the flat style
    assert reference_of(run, fixed_action_run(tmp_path / "flat", 0)).config.env.dr_noise_std == 6.0
    with pytest.raises(ConfigError, match=r"\(env.dr_noise_std differ\)"):
        reference_of(target(tmp_path / "run", "heldout"), fixed_action_run(tmp_path / "randomized", 0, "randomized"))
    with pytest.raises(ConfigError, match="records no teacher"):
        reference_of(run)
    assert main(["agreement", str(tmp_path / "run"), "--no-progress"]) == 2
    assert "--reference" in capsys.readouterr().err


def test_a_distilled_run_is_judged_against_its_teacher_by_default_while_it_is_unchanged(tmp_path: Path,
                                                                                       capsys) -> None:
    teacher = fixed_action_run(tmp_path / "teacher", 2)
    path = (teacher / CHECKPOINT_NAME).resolve()
    record = {"checkpoint": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
              "camera_style": "flat"}
    student = fixed_action_run(tmp_path / "student", 2, "randomized", raw={"teacher": record})
    assert main(["agreement", str(student), "--style", "heldout", "--runs", "1", "--steps", "20",
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert f"the run in the heldout style against {record['checkpoint']} in the flat style" in out
    assert "same action as the reference: 100.0% of 20 states" in out
    written = json.loads((student / "agreement-heldout.json").read_text())
    assert (written["agreement"], written["reference"]["checkpoint"]) == (1.0, record["checkpoint"])
    fixed_action_run(tmp_path / "retrained", 1)
    (tmp_path / "retrained" / CHECKPOINT_NAME).replace(path)  # the teacher's file, trained again since
    assert main(["agreement", str(student), "--runs", "1", "--steps", "5", "--no-progress"]) == 2
    assert "changed since it was distilled" in capsys.readouterr().err


def test_comparisons_with_other_references_are_each_kept_beside_the_teachers(tmp_path: Path) -> None:
    teacher = fixed_action_run(tmp_path / "teacher", 2)
    path = (teacher / CHECKPOINT_NAME).resolve()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    student = fixed_action_run(tmp_path / "student", 2, "randomized",
                               raw={"teacher": {"checkpoint": str(path), "sha256": digest, "camera_style": "flat"}})
    others = [fixed_action_run(tmp_path / f"other{action}", action) for action in (0, 1)]
    for reference in (None, *others, teacher):  # the teacher named explicitly: the same file as by default
        argv = ["agreement", str(student), "--runs", "1", "--steps", "10", "--no-progress"]
        assert main(argv + ([] if reference is None else ["--reference", str(reference)])) == 0
    names = {}
    for other in others:
        other_digest = hashlib.sha256((other / CHECKPOINT_NAME).read_bytes()).hexdigest()
        names[f"agreement-randomized-vs-{other_digest[:12]}.json"] = str((other / CHECKPOINT_NAME).resolve())
    names["agreement-randomized.json"] = str(path)
    assert {p.name for p in student.glob("agreement-*.json")} == set(names)
    for name, checkpoint in names.items():
        written = json.loads((student / name).read_text())
        assert written["reference"]["checkpoint"] == checkpoint
        assert written["agreement"] == (1.0 if checkpoint == str(path) else 0.0)
    # bench/agreement_table.py reads the teacher's file, or under --itself a run's comparison with itself
    assert agreement_table.read(student, "randomized", against_itself=False)["agreement"] == 1.0
    with pytest.raises(SystemExit, match="records no teacher"):
        agreement_table.read(others[0], "flat", against_itself=False)
    with pytest.raises(SystemExit, match="missing"):
        agreement_table.read(others[0], "flat", against_itself=True)
    assert main(["agreement", str(others[0]), "--reference", str(others[0]), "--runs", "1", "--steps", "10",
                 "--no-progress"]) == 0
    assert agreement_table.read(others[0], "flat", against_itself=True)["agreement"] == 1.0
    stale = student / "agreement-randomized.json"  # as files before 2026-12-17 could hold: another reference
    stale.write_text((student / next(name for name in names if "-vs-" in name)).read_text())
    with pytest.raises(SystemExit, match="not the expected reference"):
        agreement_table.read(student, "randomized", against_itself=False)
