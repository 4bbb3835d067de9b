"""The --min-return gate: a failed draw trained again with the next seed, every try kept and recorded; and the
pair gate of train --distill, where a failed student is followed by a new teacher."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
import yaml
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint
from socialdqn_agent.cli import main
from socialdqn_agent.gate import GATE_EVAL_SEED, Gate, run_gated, run_pair_gated
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.runs import CONFIG_NAME, GATE_NAME, METRICS_NAME, new_run_dir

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


@pytest.mark.parametrize("floor", ["nan", "inf", "-inf"])
def test_a_gate_needs_a_finite_floor(tmp_path: Path, capsys, floor: str) -> None:
    assert main(["train", "--runs-dir", str(tmp_path), f"--min-return={floor}"]) == 2
    assert f"--min-return must be a finite number, not {float(floor)}" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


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


def pairs_scoring(root: Path, scores: dict[str, float]) -> tuple[list[str], Callable[[int], Path],
                                                                 Callable[[Path, int], Path], Callable[[Path], float]]:
    """A ``teach(seed)`` and ``distil(teacher, seed)`` that make empty folders (teacher<seed>, student<seed>) and a
    ``score`` that reads the folder's score: the pair gate's loop on its own, real training further below."""
    made: list[str] = []

    def teach(seed: int) -> Path:
        return made_folder(f"teacher{seed}")

    def distil(teacher: Path, seed: int) -> Path:
        return made_folder(f"student{seed}-of-{teacher.name}")

    def made_folder(name: str) -> Path:
        made.append(name)
        (root / name).mkdir(parents=True)
        return root / name

    return made, teach, distil, lambda folder: scores[folder.name]


def test_a_student_that_falls_short_is_followed_by_a_new_teacher_not_by_another_student(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher5": 12.0, "student5-of-teacher5": 3.0,
                                                          "teacher6": 10.0, "student6-of-teacher6": 9.0})
    lines: list[str] = []
    teacher, student = run_pair_gated(teach, distil, score, 5, Gate(8.0, 3), log=lines.append)
    assert made == ["teacher5", "student5-of-teacher5", "teacher6", "student6-of-teacher6"]  # no seed 7
    assert (teacher.run_dir, student.run_dir) == (tmp_path / "teacher6", tmp_path / "student6-of-teacher6")
    assert (tmp_path / "latest").resolve() == tmp_path / "student6-of-teacher6"
    assert lines == ["gate: teacher seed 5 scores +12.00 greedy in its own style, at or above +8.00",
                     "gate: student seed 5 scores +3.00 greedy in its own style, under +8.00",
                     "gate: teacher seed 6 scores +10.00 greedy in its own style, at or above +8.00",
                     "gate: student seed 6 scores +9.00 greedy in its own style, at or above +8.00"]
    for name in made:
        record = json.loads((tmp_path / name / GATE_NAME).read_text())
        assert record["this"] == str(tmp_path / name)
        assert (record["kept"], record["kept_teacher"]) == (str(tmp_path / "student6-of-teacher6"),
                                                            str(tmp_path / "teacher6"))
        assert [(pair["teacher"]["seed"], pair["teacher"]["greedy_return"], pair["student"]["greedy_return"])
                for pair in record["pairs"]] == [(5, 12.0, 3.0), (6, 10.0, 9.0)]


def test_a_teacher_under_the_floor_ends_its_try_without_a_student(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher0": 2.0, "teacher1": 9.0,
                                                          "student1-of-teacher1": 8.0})
    _, student = run_pair_gated(teach, distil, score, 0, Gate(8.0, 3), log=lambda line: None)
    assert made == ["teacher0", "teacher1", "student1-of-teacher1"]  # 8.0 is at the floor: the student passes
    assert student.seed == 1
    record = json.loads((tmp_path / "teacher0" / GATE_NAME).read_text())
    assert record["pairs"][0] == {"teacher": {"run_dir": str(tmp_path / "teacher0"), "seed": 0, "greedy_return": 2.0},
                                  "student": None}


def test_without_a_passing_teacher_the_best_one_is_distilled_once(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher0": 1.0, "teacher1": 5.0, "teacher2": 5.0,
                                                          "student1-of-teacher1": 2.0})
    lines: list[str] = []
    teacher, student = run_pair_gated(teach, distil, score, 0, Gate(8.0, 3), log=lines.append)
    assert made == ["teacher0", "teacher1", "teacher2", "student1-of-teacher1"]  # the earlier of two equal bests
    assert (teacher.seed, student.run_dir) == (1, tmp_path / "student1-of-teacher1")
    assert lines[3:] == ["gate: WARNING: no teacher of 3 reached +8.00; distilling the best, seed 1 (+5.00)",
                         "gate: student seed 1 scores +2.00 greedy in its own style, under +8.00",
                         "gate: WARNING: no student reached +8.00; keeping the best, seed 1 (+2.00)"]
    record = json.loads((tmp_path / "teacher2" / GATE_NAME).read_text())
    assert [pair["student"] is None for pair in record["pairs"]] == [True, False, True]


def test_without_a_passing_student_the_best_student_and_its_teacher_are_kept(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {
        "teacher0": 9.0, "student0-of-teacher0": 1.0, "teacher1": 20.0, "student1-of-teacher1": 4.0,
        "teacher2": 15.0, "student2-of-teacher2": 3.0})
    lines: list[str] = []
    teacher, student = run_pair_gated(teach, distil, score, 0, Gate(8.0, 3), log=lines.append)
    assert len(made) == 6
    assert (teacher.run_dir, student.greedy_return) == (tmp_path / "teacher1", 4.0)
    assert (tmp_path / "latest").resolve() == tmp_path / "student1-of-teacher1"
    assert lines[-1] == "gate: WARNING: no student reached +8.00; keeping the best, seed 1 (+4.00)"
    record = json.loads((tmp_path / "teacher2" / GATE_NAME).read_text())
    assert (record["kept"], record["kept_teacher"]) == (str(tmp_path / "student1-of-teacher1"),
                                                        str(tmp_path / "teacher1"))


def test_a_failed_student_then_failed_teachers_keep_that_student_without_distilling_again(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher0": 9.0, "student0-of-teacher0": 1.0,
                                                          "teacher1": 3.0, "teacher2": -10.0})
    teacher, student = run_pair_gated(teach, distil, score, 0, Gate(8.0, 3), log=lambda line: None)
    assert made == ["teacher0", "student0-of-teacher0", "teacher1", "teacher2"]
    assert (teacher.seed, student.run_dir) == (0, tmp_path / "student0-of-teacher0")


def test_one_try_is_one_teacher_and_its_student(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher4": 9.0, "student4-of-teacher4": 1.0})
    _, student = run_pair_gated(teach, distil, score, 4, Gate(8.0, 1), log=lambda line: None)
    assert made == ["teacher4", "student4-of-teacher4"] and student.greedy_return == 1.0


def test_a_pair_gate_killed_during_a_distillation_keeps_the_verdicts_so_far(tmp_path: Path) -> None:
    made, teach, distil, score = pairs_scoring(tmp_path, {"teacher0": 9.0, "student0-of-teacher0": 1.0,
                                                          "teacher1": 9.5})

    def killed_on_the_second(teacher: Path, seed: int) -> Path:
        if seed == 1:
            raise KeyboardInterrupt
        return distil(teacher, seed)

    with pytest.raises(KeyboardInterrupt):
        run_pair_gated(teach, killed_on_the_second, score, 0, Gate(8.0, 3), log=lambda line: None)
    record = json.loads((tmp_path / "teacher1" / GATE_NAME).read_text())
    assert record["kept"] is None
    assert [(pair["teacher"]["greedy_return"], pair["student"] and pair["student"]["greedy_return"])
            for pair in record["pairs"]] == [(9.0, 1.0), (9.5, None)]


TINY_TEACHER = [*TINY_TRAIN, "--set=env.camera_style=flat",
                *(f"--set={item}" for item in ["distill.steps=12", "distill.capacity=12", "distill.min_size=4",
                                               "distill.log_every=5", "learner.batch_size=4"])]
TINY_PAIR = [*TINY_TEACHER, "--distill"]


def test_train_distill_gives_the_plain_distillation_of_the_teacher_and_points_latest_at_it(tmp_path: Path) -> None:
    threads = torch.get_num_threads()
    runs = tmp_path / "runs"
    assert main([*TINY_PAIR, "--runs-dir", str(runs), "--seed", "2", "--min-return", "-1000"]) == 0
    teacher, student = sorted(path for path in runs.iterdir() if not path.is_symlink())  # a first try that passes
    assert (runs / "latest").resolve() == student
    config = yaml.safe_load((student / CONFIG_NAME).read_text())
    assert (config["seed"], config["env"]["camera_style"]) == (2, "randomized")
    assert config["teacher"]["checkpoint"] == str((teacher / CHECKPOINT_NAME).resolve())
    record = json.loads((teacher / GATE_NAME).read_text())
    assert (record["kept"], record["kept_teacher"]) == (str(student), str(teacher))
    assert torch.get_num_threads() == threads
    plain = tmp_path / "plain"  # the old two-step flow's second step: a process of its own, as make run ran it
    subprocess.run([sys.executable, "-m", "socialdqn_agent.cli", "distill", "--teacher", str(teacher), "--runs-dir",
                    str(plain), "--no-progress", "--seed", "2"], check=True, capture_output=True,
                   env={**os.environ, "OMP_NUM_THREADS": str(threads)})
    alone = load_checkpoint(plain / "latest")["model"]
    distilled = load_checkpoint(student)["model"]
    assert all(torch.equal(distilled[key], alone[key]) for key in alone)
    taught = load_checkpoint(teacher)["model"]  # the student starts as a copy of its teacher: it moved from it
    assert any(not torch.equal(distilled[key], taught[key]) for key in taught)


def test_after_a_failed_student_train_distill_trains_the_next_seeds_plain_teacher(tmp_path: Path,
                                                                                   monkeypatch) -> None:
    scores = iter([10.0, 1.0, 10.0, 10.0])  # teacher 3 passes, its student fails, teacher 4 and its student pass
    monkeypatch.setattr("socialdqn_agent.gate.gate_score", lambda run_dir, device, progress: next(scores))
    runs = tmp_path / "runs"
    assert main([*TINY_PAIR, "--runs-dir", str(runs), "--seed", "3", "--min-return", "8"]) == 0
    folders = sorted(path for path in runs.iterdir() if not path.is_symlink())
    seeds = [(yaml.safe_load((path / CONFIG_NAME).read_text())["seed"], "teacher" in yaml.safe_load(
        (path / CONFIG_NAME).read_text())) for path in folders]
    assert seeds == [(3, False), (3, True), (4, False), (4, True)]  # teacher, student, a new teacher, its student
    assert (runs / "latest").resolve() == folders[3]
    plain = tmp_path / "plain"
    assert main([*TINY_TEACHER, "--runs-dir", str(plain), "--seed", "4"]) == 0
    retried, alone = (load_checkpoint(path)["model"] for path in (folders[2], plain / "latest"))
    assert all(torch.equal(retried[key], alone[key]) for key in alone)  # trained after a distillation, unchanged


@pytest.mark.parametrize(("command", "scores"), [
    (TINY_TRAIN, [1.0]),  # the first teacher fails; the second's score is where the gate is killed
    (TINY_PAIR, [10.0]),  # the teacher passes; its student's score is where the gate is killed
], ids=["train", "train --distill"])
def test_a_killed_gate_leaves_latest_at_the_run_before_it(tmp_path: Path, monkeypatch, command: list[str],
                                                          scores: list[float]) -> None:
    runs = tmp_path / "runs"
    before = new_run_dir(runs)  # a finished run from earlier: latest points at it
    verdicts = iter(scores)

    def score(run_dir: Path, device: str, progress: bool) -> float:
        verdict = next(verdicts, None)
        if verdict is None:
            raise KeyboardInterrupt
        return verdict

    monkeypatch.setattr("socialdqn_agent.gate.gate_score", score)
    with pytest.raises(KeyboardInterrupt):
        main([*command, "--runs-dir", str(runs), "--min-return", "8"])
    tries = sorted(path for path in runs.iterdir() if not path.is_symlink() and path != before)
    assert len(tries) == 2 and all((path / CHECKPOINT_NAME).exists() for path in tries)  # both trained
    assert (runs / "latest").resolve() == before  # not the try the gate never scored


def test_new_run_folders_of_one_second_get_a_suffix_and_link_latest_only_when_asked(tmp_path: Path,
                                                                                    monkeypatch) -> None:
    monkeypatch.setattr("socialdqn_agent.runs.time.strftime", lambda pattern: "20261218-030000")
    first = new_run_dir(tmp_path)
    second = new_run_dir(tmp_path, link=False)
    third = new_run_dir(tmp_path, link=False)
    assert [path.name for path in (first, second, third)] == ["20261218-030000", "20261218-030000-2",
                                                              "20261218-030000-3"]
    assert all(path.is_dir() for path in (first, second, third))
    assert (tmp_path / "latest").resolve() == first


def test_train_distill_without_a_gate_distils_once(tmp_path: Path) -> None:
    assert main([*TINY_PAIR, "--runs-dir", str(tmp_path)]) == 0
    teacher, student = sorted(path for path in tmp_path.iterdir() if not path.is_symlink())
    assert (tmp_path / "latest").resolve() == student
    assert yaml.safe_load((student / CONFIG_NAME).read_text())["teacher"]["checkpoint"] == str(
        (teacher / CHECKPOINT_NAME).resolve())
    assert not (teacher / GATE_NAME).exists() and not (student / GATE_NAME).exists()


@pytest.mark.parametrize(("extra", "message"), [
    (["--set=env.camera_style=randomized"], "the student's style 'randomized' is the teacher's"),
    (["--resume", "somewhere"], "--set, --runs-dir, --distill"),  # what --resume refuses, --distill among them
])
def test_train_distill_is_refused_before_the_teacher_trains(tmp_path: Path, capsys, extra: list[str],
                                                           message: str) -> None:
    assert main([*TINY_PAIR, "--runs-dir", str(tmp_path), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
