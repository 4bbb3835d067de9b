"""socialdqn distill: one world in two pictures, the teacher recorded, the student taught, misuse refused."""

from __future__ import annotations

import csv
import hashlib
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.paired import PairedEnv
from socialdqn_agent.agent_node import load_policy_and_config
from socialdqn_agent.checkpoint import (
    CHECKPOINT_NAME,
    load_checkpoint,
    network_from_checkpoint,
    network_meta,
    save_checkpoint,
)
from socialdqn_agent.cli import main
from socialdqn_agent.config import build_config
from socialdqn_agent.distill import DISTILL_LOG, Distiller, LabelledStates, Teacher, load_teacher, student_config
from socialdqn_agent.network import build_network
from socialdqn_agent.policy import EpsilonSchedule
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.runs import CONFIG_NAME, GATE_NAME

ACTIONS_PLAYED = [2, 1, 3, 0, 2, 3, 1, 1, 2, 3, 0, 3]
SMALL = ["distill.capacity=12", "distill.min_size=4", "distill.log_every=5", "distill.update_every=2",
         "learner.batch_size=4"]


def frames_of(env: SocialEnv, seed: int, actions: list[int], second: bool = False) -> list[np.ndarray]:
    """The observations' frames (or a PairedEnv's second-style frames) over ``actions``, resetting on episode end."""
    def take(obs: dict[str, np.ndarray]) -> np.ndarray:
        return env.second_frames() if second else obs["frames"]

    obs, _ = env.reset(seed=seed)
    seen = [take(obs)]
    for action in actions:
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
        seen.append(take(obs))
    return seen


@pytest.mark.parametrize(("own", "second_style"), [("randomized", "flat"), ("flat", "randomized")])
def test_the_paired_env_shows_each_style_exactly_as_a_plain_env_of_that_style_would(own: str,
                                                                                    second_style: str) -> None:
    config = SimConfig(camera_style=own, max_steps=5)  # resets inside the played actions
    paired = frames_of(PairedEnv(config, second_style), 3, ACTIONS_PLAYED)
    second = frames_of(PairedEnv(config, second_style), 3, ACTIONS_PLAYED, second=True)
    plain = frames_of(SocialEnv(config), 3, ACTIONS_PLAYED)
    plain_second = frames_of(SocialEnv(replace(config, camera_style=second_style)), 3, ACTIONS_PLAYED)
    assert len(paired) == len(plain_second) == len(ACTIONS_PLAYED) + 1
    for step, (a, b, c, d) in enumerate(zip(paired, plain, second, plain_second, strict=True)):
        assert np.array_equal(a, b), step
        assert np.array_equal(c, d), step  # a randomized second style is seeded as its own env would be
    assert any(not np.array_equal(a, c) for a, c in zip(paired, second, strict=True))  # two pictures, not one


def test_the_paired_env_refuses_the_held_out_style_and_frames_before_a_reset() -> None:
    with pytest.raises(ValueError, match="second style must be one of"):
        PairedEnv(SimConfig(camera_style="flat"), "heldout")
    with pytest.raises(RuntimeError, match="reset"):
        PairedEnv(SimConfig(camera_style="randomized"), "flat").second_frames()


def test_labelled_states_keep_the_newest_capacity_entries() -> None:
    states = LabelledStates(3, (1, 2, 2), 4, seed=0)
    for value in range(5):
        states.add(np.full((1, 2, 2), value, np.uint8), np.eye(4, dtype=np.float32)[value % 4],
                   np.full(4, value / 10, np.float32))
    assert len(states) == 3
    assert sorted(states.frames[:, 0, 0, 0].tolist()) == [2, 3, 4]  # 0 and 1 overwritten
    frames, emotion, q = states.sample(50)
    assert set(frames[:, 0, 0, 0].tolist()) <= {2, 3, 4}
    for f, e, v in zip(frames[:, 0, 0, 0], emotion, q, strict=True):  # rows stay together
        assert np.argmax(e) == f % 4 and np.allclose(v, f / 10)


def teacher_run(folder: Path, style: str = "flat") -> Path:
    torch.manual_seed(11)
    network = build_network(True, 4)
    folder.mkdir(parents=True)
    save_checkpoint(folder / CHECKPOINT_NAME, model_state=network.state_dict(), meta=network_meta(True, 4),
                    config=build_config("fast", [f"env.camera_style={style}", "env.room_scale=0.7"]).raw)
    return folder


def test_the_student_keeps_the_teachers_world_in_its_own_style_and_records_the_teacher(tmp_path: Path) -> None:
    folder = teacher_run(tmp_path / "teacher")
    teacher = load_teacher(folder)
    path = (folder / CHECKPOINT_NAME).resolve()
    assert teacher.record == {"checkpoint": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                              "camera_style": "flat"}
    config = student_config(teacher, "randomized", ["distill.steps=7"], seed=4)
    assert (config.env.camera_style, config.env.room_scale, config.seed, config.distill.steps) == (
        "randomized", 0.7, 4, 7)
    assert config.raw["teacher"] == teacher.record
    with pytest.raises(ConfigError, match="is the teacher's"):
        student_config(teacher, "flat")
    with pytest.raises(ConfigError, match="evaluation only"):
        student_config(teacher, "heldout")
    with pytest.raises(ConfigError, match="min_size"):
        student_config(teacher, "randomized", ["distill.min_size=20", "distill.capacity=10"])
    assert student_config(teacher).env.camera_style == "randomized"  # the default student style
    for change in ("env.num_emotion_classes=8", "social=false", "env.frames_per_state=4"):
        with pytest.raises(ConfigError, match="copy of the teacher's network"):
            student_config(teacher, "randomized", [change])
    with pytest.raises(ConfigError, match="--style"):
        student_config(teacher, "randomized", ["env.camera_style=flat"])


def test_an_update_moves_the_student_towards_the_teachers_q_values() -> None:
    torch.manual_seed(0)
    config = build_config("fast", ["learner.augment=none", "distill.lr=1e-3"])
    teacher_net = build_network(True, 4).eval()
    distiller = Distiller(Teacher(teacher_net, config, {}), config)
    rng = np.random.default_rng(0)
    seen = rng.integers(0, 255, (4, 8, 198, 198), dtype=np.uint8)  # the teacher's picture ...
    shown = rng.integers(0, 255, (4, 8, 198, 198), dtype=np.uint8)  # ... and the student's of the same states
    emotion = np.eye(4, dtype=np.float32)
    target = np.stack([distiller.teacher_q(f, e) for f, e in zip(seen, emotion, strict=True)]) + np.float32(0.5)

    def error() -> float:
        return float(np.mean((np.stack([distiller.student_q(f, e) for f, e in zip(shown, emotion, strict=True)])
                              - target) ** 2))

    before = error()
    for _ in range(15):
        distiller.update(shown, emotion, target)
    assert distiller.updates == 15
    assert error() < 0.5 * before


def test_with_ema_the_saved_student_is_the_moving_average_of_its_weights_and_statistics() -> None:
    torch.manual_seed(0)
    config = build_config("fast", ["learner.augment=none", "distill.lr=1e-3", "distill.ema=0.75"])
    distiller = Distiller(Teacher(build_network(True, 4).eval(), config, {}), config)
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (4, 8, 198, 198), dtype=np.uint8)
    emotion, target = np.eye(4, dtype=np.float32), rng.normal(size=(4, 4)).astype(np.float32)
    after: list[dict[str, torch.Tensor]] = []
    for _ in range(2):
        distiller.update(frames, emotion, target)
        after.append({key: value.clone() for key, value in distiller.student.state_dict().items()})
    saved = distiller.saved_network().state_dict()
    # the average starts at the first update's weights, then moves a quarter of the way to the second's
    for key in ("features.0.weight", "features.1.running_mean", "classifier.0.bias"):
        assert not torch.equal(after[0][key], after[1][key])
        assert torch.allclose(saved[key], 0.75 * after[0][key] + 0.25 * after[1][key], atol=1e-7)
    assert distiller.saved_network() is not distiller.student
    plain = Distiller(Teacher(build_network(True, 4).eval(), build_config("fast"), {}), build_config("fast"))
    assert plain.saved_network() is plain.student
    with pytest.raises(ValueError, match="ema must be null or a decay"):
        build_config("fast", ["distill.ema=1.0"])


def test_the_average_changes_what_is_saved_and_not_how_the_student_learns(tmp_path: Path) -> None:
    folder = teacher_run(tmp_path / "teacher")
    saved = {}
    for ema in ("null", "0.5"):
        runs = tmp_path / f"runs-{ema}"
        assert main(["distill", "--teacher", str(folder), "--steps", "12", "--runs-dir", str(runs), "--no-progress",
                     *(f"--set={item}" for item in [*SMALL, f"distill.ema={ema}"])]) == 0
        saved[ema] = load_checkpoint(runs / "latest")
    plain, averaged = saved["null"], saved["0.5"]
    assert "student" not in plain and plain["train_state"]["averaged"] == 0
    assert averaged["train_state"]["averaged"] == averaged["train_state"]["updates"] == 5
    # the student's own weights are those of the run without the average; the checkpoint's network is not
    assert all(torch.equal(averaged["student"][key], value) for key, value in plain["model"].items())
    assert any(not torch.equal(averaged["model"][key], value) for key, value in plain["model"].items())
    assert plain["train_state"]["agreement"] == averaged["train_state"]["agreement"]


def test_a_distil_run_is_an_ordinary_run_folder(tmp_path: Path, capsys) -> None:
    folder = teacher_run(tmp_path / "teacher")
    runs = tmp_path / "runs"
    code = main(["distill", "--teacher", str(folder), "--steps", "12", "--runs-dir", str(runs), "--no-progress",
                 *(f"--set={item}" for item in SMALL)])
    output = capsys.readouterr()
    assert code == 0, output.err
    run = runs / "latest"
    config = yaml.safe_load((run / CONFIG_NAME).read_text())
    assert config["env"]["camera_style"] == "randomized" and config["teacher"]["camera_style"] == "flat"
    with open(run / DISTILL_LOG, newline="") as handle:
        rows = list(csv.DictReader(handle))
    # states from step 0 on; updates every 2nd step once 4 are held: steps 4, 6, ..., 12
    assert [(int(r["steps"]), int(r["updates"]), int(r["states"])) for r in rows] == [(5, 1, 6), (10, 4, 11),
                                                                                     (12, 5, 12)]
    data = load_checkpoint(run)
    assert data["train_state"]["updates"] == 5 and data["train_state"]["teacher"] == config["teacher"]
    student, _ = network_from_checkpoint(data)
    teacher, _ = network_from_checkpoint(load_checkpoint(folder))
    assert any(not torch.equal(a, b) for a, b in zip(student.state_dict().values(), teacher.state_dict().values(),
                                                     strict=True))
    assert main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "was not written by socialdqn train" in capsys.readouterr().err
    code = main(["evaluate", str(run), "--runs", "1", "--steps", "3", "--policy", "greedy", "--no-progress"])
    assert code == 0 and "greedy" in capsys.readouterr().out
    assert main(["report", str(run)]) == 0
    assert sorted(path.name for path in (run / "plots").iterdir()) == ["distillation.png", "fig9_greedy_vs_random.png"]
    # the agent node acts on it as on any run: the student's network, the teacher's world and spacing
    policy, acting, source = load_policy_and_config(str(run / CHECKPOINT_NAME), "fast", EpsilonSchedule(), 0, "cpu")
    assert (acting.social, acting.num_emotion_classes, acting.frame_interval_s) == (True, 4, 1.0)
    assert all(torch.equal(a, b) for a, b in zip(policy.network.state_dict().values(), student.state_dict().values(),
                                                 strict=True))


def test_distill_refuses_a_teacher_trained_in_the_students_style(tmp_path: Path, capsys) -> None:
    folder = teacher_run(tmp_path / "teacher", style="randomized")
    code = main(["distill", "--teacher", str(folder), "--runs-dir", str(tmp_path / "runs"), "--no-progress"])
    assert code == 2 and "is the teacher's" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()  # refused before a run folder exists


RUN_AND_LIST_MODULES = """
import sys
from socialdqn_agent.cli import main
code = main(sys.argv[1:])
print(code, sorted(name for name in sys.modules if name.startswith("sim_human")))
"""


def test_distillation_never_imports_the_held_out_style(tmp_path: Path) -> None:
    folder = teacher_run(tmp_path / "teacher")
    done = subprocess.run([sys.executable, "-c", RUN_AND_LIST_MODULES, "distill", "--teacher", str(folder),
                           "--steps", "6", "--runs-dir", str(tmp_path / "runs"), "--no-progress",
                           *(f"--set={item}" for item in SMALL)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    code, modules = done.stdout.splitlines()[-1].split(" ", 1)
    assert code == "0" and "'sim_human.paired'" in modules and "'sim_human.randomized'" in modules
    assert "sim_human.heldout" not in modules


class Killed(Exception):
    """Stands in for the process being killed mid-run."""


@pytest.mark.parametrize("ema", [None, 0.5])
def test_a_killed_distillation_resumes_into_the_run_it_would_have_been(tmp_path: Path, capsys, monkeypatch,
                                                                        ema: float | None) -> None:
    folder = teacher_run(tmp_path / "teacher")
    # a ring of 16 states, so the rebuild at step 20 (21 states seen) must leave out the first 5
    small = ["distill.capacity=16", "distill.min_size=10", "distill.log_every=10", "distill.update_every=2",
             "learner.batch_size=4", f"distill.ema={'null' if ema is None else ema}"]
    command = ["distill", "--teacher", str(folder), "--steps", "30", "--no-progress",
               *(f"--set={item}" for item in small)]
    assert main([*command, "--runs-dir", str(tmp_path / "whole")]) == 0
    whole = (tmp_path / "whole" / "latest").resolve()
    runs = tmp_path / "runs"
    step = PairedEnv.step
    calls = {"n": 0}

    def dies_at_step_25(self, action):
        calls["n"] += 1
        if calls["n"] == 25:
            raise Killed
        return step(self, action)

    monkeypatch.setattr(PairedEnv, "step", dies_at_step_25)
    with pytest.raises(Killed):
        main([*command, "--runs-dir", str(runs)])
    run = (runs / "latest").resolve()
    killed = load_checkpoint(run)["train_state"]
    # the checkpoint of step 20: updates every 2nd step once 10 states are held: steps 10, 12, ..., 20
    assert (killed["steps"], killed["updates"], len(killed["actions"])) == (20, 6, 20)
    with open(run / DISTILL_LOG, "a", newline="") as handle:  # a row written after it, as a kill can leave
        handle.write("24,8,0.1,0.5,1,16,1.0\n")
    monkeypatch.setattr(PairedEnv, "step", step)
    capsys.readouterr()
    for extra in (["--steps", "40"], ["--seed", "3"], ["--set", "distill.lr=1e-3"], ["--runs-dir", str(runs)]):
        assert main(["distill", "--resume", str(runs / "latest"), *extra]) == 2
        assert "own config" in capsys.readouterr().err
    assert main(["distill", "--resume", str(runs / "latest"), "--no-progress"]) == 0
    assert "at step 20 of 30" in capsys.readouterr().out

    def logged(folder: Path) -> list[dict[str, str]]:
        with open(folder / DISTILL_LOG, newline="") as handle:
            return list(csv.DictReader(handle))

    rows = logged(run)
    assert [(int(r["steps"]), int(r["updates"]), int(r["states"])) for r in rows] == [(10, 1, 11), (20, 6, 16),
                                                                                      (30, 11, 16)]
    assert float(rows[2]["wall_s"]) >= float(rows[1]["wall_s"])  # the wall time goes on from the checkpoint
    unclocked = [{key: value for key, value in row.items() if key != "wall_s"} for row in rows]
    assert unclocked == [{key: value for key, value in row.items() if key != "wall_s"} for row in logged(whole)]
    resumed, uninterrupted = load_checkpoint(run), load_checkpoint(whole)
    for entry in ("model", *(() if ema is None else ("student",))):  # the student and its average, bit for bit
        assert all(torch.equal(value, uninterrupted[entry][key]) for key, value in resumed[entry].items()), entry
    adam, whole_adam = resumed["optimizer"]["state"], uninterrupted["optimizer"]["state"]
    assert int(adam[0]["step"]) == 11
    assert all(torch.equal(adam[index]["exp_avg_sq"], whole_adam[index]["exp_avg_sq"]) for index in whole_adam)
    state = resumed["train_state"]
    assert torch.equal(state["actions"], uninterrupted["train_state"]["actions"])
    assert state["state_sha256"] == uninterrupted["train_state"]["state_sha256"]
    assert [entry["steps"] for entry in state["resumed"]] == [20]
    assert state["averaged"] == (0 if ema is None else 11)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "has finished (30 of 30 steps)" in capsys.readouterr().err


def seemingly_killed(teacher: Path, runs: Path, steps: int) -> tuple[Path, dict]:
    """A finished distillation of ``steps`` steps whose config asks for 20: it looks killed at its last checkpoint."""
    assert main(["distill", "--teacher", str(teacher), "--steps", str(steps), "--runs-dir", str(runs), "--no-progress",
                 *(f"--set={item}" for item in SMALL)]) == 0
    run = (runs / "latest").resolve()
    config = yaml.safe_load((run / CONFIG_NAME).read_text())
    config["distill"]["steps"] = 20
    (run / CONFIG_NAME).write_text(yaml.safe_dump(config))
    return run, config


def test_a_resume_whose_replay_reaches_another_world_is_refused(tmp_path: Path, capsys) -> None:
    folder = teacher_run(tmp_path / "teacher")
    run, _ = seemingly_killed(folder, tmp_path / "runs", 10)
    student = load_checkpoint(run)
    recorded = student["train_state"]["actions"].clone()
    student["train_state"]["actions"][3] = (int(recorded[3]) + 1) % 4  # as another simulator would diverge
    torch.save(student, run / CHECKPOINT_NAME)
    capsys.readouterr()
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "reached another world than the killed run's" in capsys.readouterr().err
    student["train_state"]["actions"] = recorded[:-1]
    torch.save(student, run / CHECKPOINT_NAME)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "records 9 actions for 10 steps" in capsys.readouterr().err
    del student["train_state"]["actions"]  # as distill wrote it before the exact resume
    torch.save(student, run / CHECKPOINT_NAME)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "records no actions" in capsys.readouterr().err
    student["train_state"]["actions"] = recorded
    student["network"]["preprocessing"] = "person-silhouette"  # a student that learned from other frames
    torch.save(student, run / CHECKPOINT_NAME)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "preprocessed as 'person-silhouette'" in capsys.readouterr().err
    del student["network"]["preprocessing"]  # as every checkpoint before the header named it
    torch.save(student, run / CHECKPOINT_NAME)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 0  # the file as written resumes


def test_a_distillation_whose_teacher_changed_is_not_resumed(tmp_path: Path, capsys) -> None:
    folder = teacher_run(tmp_path / "teacher")
    run, config = seemingly_killed(folder, tmp_path / "runs", 12)
    data = load_checkpoint(folder)
    data["model"] = {key: value + 1 for key, value in data["model"].items()}
    torch.save(data, folder / CHECKPOINT_NAME)
    capsys.readouterr()
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "changed since" in capsys.readouterr().err
    trained = tmp_path / "trained"
    teacher_run(trained)
    assert main(["distill", "--resume", str(trained), "--no-progress"]) == 2
    assert "did not write it" in capsys.readouterr().err
    student = load_checkpoint(run)
    del student["optimizer"]  # as distill wrote it before it could resume
    torch.save(student, run / CHECKPOINT_NAME)
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "from before distillations could resume" in capsys.readouterr().err
    student["optimizer"] = {}
    torch.save(student, run / CHECKPOINT_NAME)
    config["distill"]["ema"] = 0.99  # a config that averages, a checkpoint without the student's own weights
    (run / CONFIG_NAME).write_text(yaml.safe_dump(config))
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "holds no student weights besides the average" in capsys.readouterr().err
    student["student"] = student["model"]
    torch.save(student, run / CHECKPOINT_NAME)
    config["distill"]["ema"] = None  # the other way round: the average would be taken for the student
    (run / CONFIG_NAME).write_text(yaml.safe_dump(config))
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "does not average the student (distill.ema) but its checkpoint holds student weights" in (
        capsys.readouterr().err)
    (run / CHECKPOINT_NAME).unlink()  # killed before its first checkpoint
    assert main(["distill", "--resume", str(run), "--no-progress"]) == 2
    assert "before its first checkpoint" in capsys.readouterr().err


def test_a_gated_distillation_teaches_the_next_seed_when_the_student_falls_short(tmp_path: Path, capsys) -> None:
    folder = teacher_run(tmp_path / "teacher")
    runs = tmp_path / "runs"
    assert main(["distill", "--teacher", str(folder), "--steps", "12", "--runs-dir", str(runs), "--no-progress",
                 "--seed", "7", "--min-return", "1000", "--tries", "2",
                 *(f"--set={item}" for item in [*SMALL, "evaluation.runs=1", "evaluation.steps=10"])]) == 0
    students = sorted(path for path in runs.iterdir() if not path.is_symlink())
    assert [yaml.safe_load((path / CONFIG_NAME).read_text())["seed"] for path in students] == [7, 8]
    record = json.loads((students[0] / GATE_NAME).read_text())
    assert [(a["seed"], a["run_dir"]) for a in record["attempts"]] == [(7, str(students[0])), (8, str(students[1]))]
    assert (runs / "latest").resolve() == Path(record["kept"])
    plain = tmp_path / "plain"
    assert main(["distill", "--teacher", str(folder), "--steps", "12", "--runs-dir", str(plain), "--no-progress",
                 "--seed", "8", *(f"--set={item}" for item in SMALL)]) == 0
    first, retried = (load_checkpoint(path)["model"] for path in students)
    alone = load_checkpoint(plain / "latest")["model"]
    assert all(torch.equal(retried[key], alone[key]) for key in alone)  # the retry is seed 8's plain run
    assert any(not torch.equal(first[key], alone[key]) for key in alone)
    assert main(["distill", "--resume", str(students[0]), "--min-return", "8"]) == 2
    assert "--resume continues one run: no --min-return" in capsys.readouterr().err
