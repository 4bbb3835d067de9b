"""A floor on the run a user keeps: a draw whose greedy return in its own style falls under it is trained
again with the next seed, up to a number of tries.

Why: one seed of a recipe is one draw, and a few draws fail. Of 16 teachers on record (docs/transfer.md,
"Keeping a failed draw out of make run"), the two under +8 in their flat style had weak students too
(+0.60 and -0.60), and of the other 14 teachers' 20 students one scored +0.00 where the same teacher
distilled again gave +11.24. Only the run's own style is looked at, never the held-out one, and on
evaluation episodes of the gate's own, so the kept run's ``socialdqn evaluate`` is a fresh measurement.

It selects, so it is for the policy a user deploys (``make run``), never for measuring a recipe: a sweep
or ``socialdqn aggregate`` over gated runs would report the draws that passed. Every try keeps its folder
and records the gate's verdict in ``gate.json``; ``<runs>/latest`` points at the kept one once the gate has
decided (the tries' folders do not move it, so a killed gate leaves it where it was).

A teacher and its student can also be gated as one try (:func:`run_pair_gated`, ``socialdqn train
--distill``): a student that falls short is followed by a new teacher, not by another student of the same
one, since a weak teacher that slipped through its own gate gave weak students on every seed tried
(docs/transfer.md, "Four more fresh draws").
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from socialdqn_common.files import atomic_write_text

from socialdqn_agent.evaluate import evaluate_policies, load_target
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.runs import GATE_NAME, link_latest

DEFAULT_TRIES = 3
GATE_EVAL_SEED = 30_000  # the protocol's episodes for the gate: none of those `socialdqn evaluate` reports by default


@dataclass(frozen=True)
class Gate:
    """Keep the first try whose greedy return in its own style (the paper's protocol) is at least
    ``min_return``; after ``tries`` without one, keep the best of them."""

    min_return: float
    tries: int

    def __post_init__(self) -> None:
        if self.tries < 1:
            raise ConfigError(f"--tries must be >= 1, not {self.tries}")
        if not math.isfinite(self.min_return):  # nan or inf: no try could pass, all would run
            raise ConfigError(f"--min-return must be a finite number, not {self.min_return}")


@dataclass(frozen=True)
class Attempt:
    run_dir: Path
    seed: int
    greedy_return: float


def gate_score(run_dir: Path, device: str, progress: bool = True) -> float:
    """The greedy mean return, paper protocol in the run's own style, on episodes of the gate's own: the kept
    run's `socialdqn evaluate` (seed 0) is then a fresh measurement, not the number it was selected on."""
    target = load_target(run_dir, device=device)
    return evaluate_policies(target, ["greedy"], seed=GATE_EVAL_SEED, progress=progress)["greedy"]["mean_return"]


def kept_attempt(attempts: list[Attempt], gate: Gate) -> Attempt:
    """The first try that passed, else the best (the earliest of equals)."""
    for attempt in attempts:
        if attempt.greedy_return >= gate.min_return:
            return attempt
    return max(attempts, key=lambda attempt: attempt.greedy_return)


def run_gated(train: Callable[[int], Path], score: Callable[[Path], float], first_seed: int, gate: Gate,
              log: Callable[[str], None] = print) -> Attempt:
    """Train (``train(seed)`` returns the run folder) and score until a try passes or the tries run out;
    each try's seed is the previous one's plus one. Returns the kept try, which ``latest`` then points at;
    ``train`` makes its folder without moving ``latest`` (``new_run_dir(..., link=False)``), so a killed gate
    leaves it where it was."""
    attempts: list[Attempt] = []
    for seed in range(first_seed, first_seed + gate.tries):
        attempts.append(_scored(train(seed), seed, score, gate, log))
        _record(attempts, gate, None)  # a kill before the gate decides keeps the verdicts so far
        if attempts[-1].greedy_return >= gate.min_return:
            break
    kept = kept_attempt(attempts, gate)
    if kept.greedy_return < gate.min_return:
        log(f"gate: WARNING: no try of {gate.tries} reached {gate.min_return:+.2f}; keeping the best, "
            f"seed {kept.seed} ({kept.greedy_return:+.2f})")
    _record(attempts, gate, kept)
    link_latest(kept.run_dir)
    return kept


@dataclass(frozen=True)
class Pair:
    """One try of the pair gate: a teacher and, if it passed its gate, its student (same seed)."""

    teacher: Attempt
    student: Attempt | None = None


def run_pair_gated(teach: Callable[[int], Path], distil: Callable[[Path, int], Path], score: Callable[[Path], float],
                   first_seed: int, gate: Gate, log: Callable[[str], None] = print) -> tuple[Attempt, Attempt]:
    """Each try trains a teacher (``teach(seed)``) and scores it; one that passes is distilled
    (``distil(teacher_dir, seed)``) and its student scored. The first student that passes is kept;
    a failed teacher or student ends its try, and the next try starts from a new teacher with the next
    seed. After ``gate.tries`` tries the best student is kept, and if no teacher passed, the best
    teacher is distilled once. So at most ``tries`` teachers and ``tries`` students are trained, as with
    the two steps gated apart, and a first try that passes is exactly the ungated pair of its seed.
    Returns the kept teacher and student; ``latest`` then points at the student (``teach`` and ``distil``
    make their folders without moving it, as in :func:`run_gated`)."""
    def student_of(teacher: Attempt) -> Attempt:
        return _scored(distil(teacher.run_dir, teacher.seed), teacher.seed, score, gate, log, "student")

    pairs: list[Pair] = []
    for seed in range(first_seed, first_seed + gate.tries):
        teacher = _scored(teach(seed), seed, score, gate, log, "teacher")
        pairs.append(Pair(teacher))
        _record_pairs(pairs, gate, None)  # a kill before the gate decides keeps the verdicts so far
        if teacher.greedy_return < gate.min_return:
            continue
        student = student_of(teacher)
        pairs[-1] = Pair(teacher, student)
        _record_pairs(pairs, gate, None)
        if student.greedy_return >= gate.min_return:
            break
    if all(pair.student is None for pair in pairs):
        best = kept_attempt([pair.teacher for pair in pairs], gate)
        log(f"gate: WARNING: no teacher of {gate.tries} reached {gate.min_return:+.2f}; distilling the best, "
            f"seed {best.seed} ({best.greedy_return:+.2f})")
        index = next(i for i, pair in enumerate(pairs) if pair.teacher is best)
        pairs[index] = Pair(best, student_of(best))
    students = [pair.student for pair in pairs if pair.student is not None]
    kept_student = kept_attempt(students, gate)
    kept_teacher = next(pair.teacher for pair in pairs if pair.student is kept_student)
    if kept_student.greedy_return < gate.min_return:
        log(f"gate: WARNING: no student reached {gate.min_return:+.2f}; keeping the best, seed {kept_student.seed} "
            f"({kept_student.greedy_return:+.2f})")
    _record_pairs(pairs, gate, (kept_teacher, kept_student))
    link_latest(kept_student.run_dir)
    return kept_teacher, kept_student


def _scored(run_dir: Path, seed: int, score: Callable[[Path], float], gate: Gate, log: Callable[[str], None],
            role: str = "") -> Attempt:
    """``run_dir`` scored, with one log line of its verdict (``role``, teacher or student, names it in a pair)."""
    attempt = Attempt(run_dir, seed, score(run_dir))
    passed = attempt.greedy_return >= gate.min_return
    log(f"gate: {role + ' ' if role else ''}seed {seed} scores {attempt.greedy_return:+.2f} greedy in its own "
        f"style, {'at or above' if passed else 'under'} {gate.min_return:+.2f}")
    return attempt


def _record_pairs(pairs: list[Pair], gate: Gate, kept: tuple[Attempt, Attempt] | None) -> None:
    """Every folder's ``gate.json`` for the pair gate: the rule, every try's teacher and student (null where
    its teacher failed), and the kept pair (null while undecided)."""
    record = {**_rule(gate), "kept": None if kept is None else str(kept[1].run_dir.resolve()),
              "kept_teacher": None if kept is None else str(kept[0].run_dir.resolve()),
              "pairs": [{"teacher": _entry(pair.teacher),
                         "student": None if pair.student is None else _entry(pair.student)} for pair in pairs]}
    _write(record, [attempt.run_dir for pair in pairs for attempt in (pair.teacher, pair.student)
                    if attempt is not None])


def _record(attempts: list[Attempt], gate: Gate, kept: Attempt | None) -> None:
    """Every try's ``gate.json``: the rule, all tries so far, and the kept one (null while undecided)."""
    record = {**_rule(gate), "kept": None if kept is None else str(kept.run_dir.resolve()),
              "attempts": [_entry(attempt) for attempt in attempts]}
    _write(record, [attempt.run_dir for attempt in attempts])


def _rule(gate: Gate) -> dict[str, Any]:
    """The gate's rule as every gate.json states it."""
    return {"min_return": gate.min_return, "tries": gate.tries, "evaluation_seed": GATE_EVAL_SEED}


def _entry(attempt: Attempt) -> dict[str, Any]:
    """One try as gate.json lists it: its seed, score and folder (absolute)."""
    return {**asdict(attempt), "run_dir": str(attempt.run_dir.resolve())}


def _write(record: dict[str, Any], folders: list[Path]) -> None:
    """``record`` as each folder's ``gate.json``, with that folder as ``this``."""
    for folder in folders:
        atomic_write_text(folder / GATE_NAME, json.dumps({**record, "this": str(folder.resolve())}, indent=2) + "\n")
