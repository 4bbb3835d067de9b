"""socialdqn agreement: the run's and the emotion-only floor's decisions against a reference on one state."""

from __future__ import annotations

import json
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
from socialdqn_agent.evaluate import EVAL_SEED_OFFSET, load_target
from socialdqn_agent.network import build_network
from socialdqn_agent.presets import ConfigError
from socialdqn_common.actions import ACTIONS

WORLD = ["env.room_scale=0.7"]


def fixed_action_run(folder: Path, action: int, style: str = "flat", overrides: tuple[str, ...] = (),
                     raw: dict | None = None) -> Path:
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


def test_each_state_is_judged_against_the_references_choice_and_so_is_the_emotion_only_floor(tmp_path: Path) -> None:
    reference = fixed_action_run(tmp_path / "reference", 3)
    same = decision_agreement(load_target(fixed_action_run(tmp_path / "same", 3, "randomized")),
                              reference_of(load_target(tmp_path / "same"), reference), runs=2, steps=30,
                              progress=False)
    assert (same["states"], same["agreement"], same["style"], same["reference_style"]) == (60, 1.0, "randomized",
                                                                                           "flat")
    assert same["pairs"]["counts"] == [[0] * 4] * 3 + [[0, 0, 0, 60]]  # every state: handshake, handshake
    other = decision_agreement(load_target(fixed_action_run(tmp_path / "other", 1, "randomized")),
                               reference_of(load_target(tmp_path / "other"), reference), runs=2, steps=30,
                               progress=False)
    assert other["agreement"] == 0.0 and other["pairs"]["counts"][3] == [0, 60, 0, 0]
    # the floor agrees on exactly the classes whose fixed action is the reference's, handshake
    assert other["emotion_actions"] == same["emotion_actions"]
    seen = {name: row for name, row in other["by_emotion"].items() if row["states"]}
    assert sum(row["states"] for row in seen.values()) == 60 and len(seen) >= 2
    for name, row in seen.items():
        assert row["emotion_only_agreement"] == (1.0 if other["emotion_actions"][name] == "handshake" else 0.0), name
    expected = sum(row["states"] for name, row in seen.items() if other["emotion_actions"][name] == "handshake")
    assert other["emotion_only_agreement"] == round(expected / 60, 4)


class Recorder(torch.nn.Module):
    """A network that remembers the frames it was shown."""

    def __init__(self, network: torch.nn.Module) -> None:
        super().__init__()
        self.network, self.seen = network, []

    def forward(self, frames: torch.Tensor, emotion: torch.Tensor) -> torch.Tensor:
        self.seen.append(frames[0].numpy().copy())
        return self.network(frames, emotion)


def test_the_reference_sees_the_states_the_run_acts_on_in_its_own_style(tmp_path: Path) -> None:
    run = load_target(fixed_action_run(tmp_path / "run", 1, "randomized"))
    reference = reference_of(run, fixed_action_run(tmp_path / "reference", 1))
    recorder = Recorder(reference.network)
    decision_agreement(run, replace(reference, network=recorder), runs=2, steps=6, seed=4, progress=False)
    flat = SocialEnv(replace(run.env, camera_style="flat"))  # the same world, as the reference was trained on it
    expected = []
    for episode in range(2):
        obs, _ = flat.reset(seed=4 + EVAL_SEED_OFFSET + episode)  # the evaluation protocol's episodes
        for _ in range(6):
            expected.append(obs["frames"])
            obs, _, terminated, truncated, _ = flat.step(1)  # the run's one action drives the world
            if terminated or truncated:
                obs, _ = flat.reset()
    assert len(recorder.seen) == 12 and all(np.array_equal(a, b) for a, b in zip(recorder.seen, expected, strict=True))


def test_a_reference_from_another_world_or_none_at_all_is_refused(tmp_path: Path, capsys) -> None:
    run = load_target(fixed_action_run(tmp_path / "run", 0, "randomized"))
    other_world = fixed_action_run(tmp_path / "other", 0, overrides=("env.room_scale=1.0",))
    with pytest.raises(ConfigError, match="another world"):
        reference_of(run, other_world)
    with pytest.raises(ConfigError, match="records no teacher"):
        reference_of(run)
    assert main(["agreement", str(tmp_path / "run"), "--no-progress"]) == 2
    assert "--reference" in capsys.readouterr().err


def test_a_distilled_run_is_judged_against_its_teacher_by_default(tmp_path: Path, capsys) -> None:
    teacher = fixed_action_run(tmp_path / "teacher", 2)
    record = {"checkpoint": str((teacher / CHECKPOINT_NAME).resolve()), "sha256": "-", "camera_style": "flat"}
    student = fixed_action_run(tmp_path / "student", 2, "randomized", raw={"teacher": record})
    assert main(["agreement", str(student), "--style", "heldout", "--runs", "1", "--steps", "20",
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert f"the run in the heldout style against {record['checkpoint']} in the flat style" in out
    assert "same action as the reference: 100.0% of 20 states" in out
    written = json.loads((student / "agreement-heldout.json").read_text())
    assert (written["agreement"], written["reference"]["checkpoint"]) == (1.0, record["checkpoint"])
