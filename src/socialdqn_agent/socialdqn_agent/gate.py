"""A floor on the run a user keeps: a draw whose greedy return in its own style falls under it is trained
again with the next seed, up to a number of tries.

Why: one seed of a recipe is one draw, and a few draws fail. Of 16 teachers on record (docs/transfer.md,
"Keeping a failed draw out of make run"), the two under +8 in their flat style had weak students too
(+0.60 and -0.60), and of the other 14 teachers' 20 students one scored +0.00 where the same teacher
distilled again gave +11.24. Only the run's own style is looked at, never the held-out one, and on
evaluation episodes of the gate's own, so the kept run's ``socialdqn evaluate`` is a fresh measurement.

It selects, so it is for the policy a user deploys (``make run``), never for measuring a recipe: a sweep
or ``socialdqn aggregate`` over gated runs would report the draws that passed. Every try keeps its folder
and records the gate's verdict in ``gate.json``; ``<runs>/latest`` points at the kept one.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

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
    each try's seed is the previous one's plus one. Returns the kept try, which ``latest`` then points at."""
    attempts: list[Attempt] = []
    for seed in range(first_seed, first_seed + gate.tries):
        run_dir = train(seed)
        attempts.append(Attempt(run_dir, seed, score(run_dir)))
        passed = attempts[-1].greedy_return >= gate.min_return
        log(f"gate: seed {seed} scores {attempts[-1].greedy_return:+.2f} greedy in its own style, "
            f"{'at or above' if passed else 'under'} {gate.min_return:+.2f}")
        _record(attempts, gate, None)  # a kill before the gate decides keeps the verdicts so far
        if passed:
            break
    kept = kept_attempt(attempts, gate)
    if kept.greedy_return < gate.min_return:
        log(f"gate: WARNING: no try of {gate.tries} reached {gate.min_return:+.2f}; keeping the best, "
            f"seed {kept.seed} ({kept.greedy_return:+.2f})")
    _record(attempts, gate, kept)
    link_latest(kept.run_dir)
    return kept


def _record(attempts: list[Attempt], gate: Gate, kept: Attempt | None) -> None:
    """Every try's ``gate.json``: the rule, all tries so far, and the kept one (null while undecided)."""
    record = {"min_return": gate.min_return, "tries": gate.tries, "evaluation_seed": GATE_EVAL_SEED,
              "kept": None if kept is None else str(kept.run_dir.resolve()),
              "attempts": [{**asdict(a), "run_dir": str(a.run_dir.resolve())} for a in attempts]}
    for attempt in attempts:
        atomic_write_text(attempt.run_dir / GATE_NAME,
                          json.dumps({**record, "this": str(attempt.run_dir.resolve())}, indent=2) + "\n")
