"""The transfer measurements on record in one table and one plot: each configuration's greedy return in its
own style and in the held-out style, and the share of its advantage over random kept, with 95 % intervals.

Reads only the ``socialdqn aggregate`` files in the repo (``docs/img/transfer-seeds/*/{own,heldout}/
aggregate.json``), so it needs no run folder: each row names the groups it pools, every one of which must
match exactly one group of its folder. Means get rliable's bootstrap CI (``socialdqn aggregate``'s), the
share kept the paired bootstrap of ``bench/kept_intervals.py``. The emotion-only floor never reads the
frames, so it is the same in both styles.
"""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from kept_intervals import paired_runs  # noqa: E402
from socialdqn_agent.aggregate import Run, interval_estimates, transfer  # noqa: E402
from socialdqn_agent.report import save_figure  # noqa: E402

RECORD = Path(__file__).resolve().parent.parent / "docs" / "img" / "transfer-seeds"
EVERY_2 = "distill.update_every=2 env.camera_style=randomized social=True"


class Row(NamedTuple):
    name: str
    # (a folder under RECORD with own/ and heldout/, a text in exactly one of its held-out groups' labels)
    sources: tuple[tuple[str, str], ...]


ROWS = (
    Row("flat renderer, DQN (`flat`)", (("augment", "camera_style=flat learner.augment=none"),)),
    Row("flat renderer, DQN + shifts", (("augment", "camera_style=flat learner.augment=shift"),)),
    Row("randomized, DQN", (("augment", "camera_style=randomized learner.augment=none"),)),
    Row("randomized, DQN + shifts (`make run` until 2026-12-17)",
        (("augment", "camera_style=randomized learner.augment=shift"),)),
    Row("randomized, DQN + shifts, face labels by the detector's recall", ((".", "face_labels=recall"),)),
    Row("distilled, one update every 4 steps (nine teachers, four of them gated)",
        (("distill-ten", "update_every=4"), ("every2", "update_every=4"))),
    Row("distilled, one update every 2 steps, the same nine teachers",
        (("distill", "update_every=2"), ("every2", "update_every=2"))),
    Row("distilled, one update every 2 steps (`make run`'s recipe): every ungated draw",
        (("distill-ten", EVERY_2), ("fresh", "fast"), ("fresh2", "fast"), ("fresh3", "fast"))),
    Row("the same recipe, face labels by the detector's recall (ungated)", (("recall-distilled", "fast"),)),
    Row("the same recipe, the students `make run`'s pair gate kept (four starts; selected, not a recipe's draws)",
        (("pair", "fast"),)),
    Row("image only: flat renderer, DQN",
        (("distill-ten", "camera_style=flat social=False"), ("image-only", "env.camera_style=flat"))),
    Row("image only: randomized, DQN + shifts", ((".", "social=False"),)),
    Row("image only: distilled, every 2",
        (("distill-ten", "update_every=2 env.camera_style=randomized social=False"),
         ("image-only", "env.camera_style=randomized"))),
)


class Summary(NamedTuple):
    row: Row
    runs: list[Run]
    own: tuple[float, float, float]  # mean, CI low, CI high
    heldout: tuple[float, float, float]
    kept: dict


class Floors(NamedTuple):
    random: float
    emotion_only: float  # with the 12 m face labels, which every row but one uses
    emotion_only_recall: float | None  # with the face labels by the detector's recall (its one row)


def record_floors(record: Path) -> Floors:
    """The floors on record (one evaluation seed, so one value each); groups evaluated without a floor policy
    were given the same."""
    groups = [g for path in sorted(record.glob("**/aggregate.json")) for g in json.loads(path.read_text())["groups"]]
    randoms = {g["random_mean"] for g in groups if g["random_mean"] is not None}
    by_labels: dict[bool, set[float]] = {False: set(), True: set()}
    for g in groups:
        if g["emotion_only_mean"] is not None:
            by_labels["face_labels=recall" in g["label"]].add(g["emotion_only_mean"])
    if len(randoms) != 1 or len(by_labels[False]) != 1 or len(by_labels[True]) > 1:
        raise SystemExit(f"not one floor on record: random {sorted(randoms)}, emotion-only {sorted(by_labels[False])}"
                         f" (recall labels {sorted(by_labels[True])})")
    return Floors(randoms.pop(), by_labels[False].pop(), by_labels[True].pop() if by_labels[True] else None)


def pooled_runs(row: Row, record: Path, random: float) -> list[Run]:
    runs: list[Run] = []
    for folder, text in row.sources:
        matches = [group_runs for held, group_runs in paired_runs(record / folder, random) if text in held["label"]]
        if len(matches) != 1:
            raise SystemExit(f"{row.name}: {len(matches)} groups of {folder} match {text!r}, not one")
        runs += matches[0]
    return runs


def mean_ci(scores: list[float], reps: int) -> tuple[float, float, float]:
    points, intervals = interval_estimates(np.array(scores), reps, 0)
    return float(points[0]), float(intervals[0][0]), float(intervals[1][0])


def summarize(row: Row, record: Path, random: float, reps: int) -> Summary:
    runs = pooled_runs(row, record, random)
    return Summary(row, runs, mean_ci([run.own[0] for run in runs], reps), mean_ci([run.greedy for run in runs], reps),
                   transfer(runs, reps, 0))


def _interval(low: float, high: float, fmt: str) -> str:
    return f"[{low:{fmt}}, {high:{fmt}}]"


def table(summaries: list[Summary]) -> str:
    lines = ["| configuration | seeds | own style [95 % CI] | held-out [95 % CI] "
             "| advantage kept, of the means [95 % CI] |",
             "|---|---|---|---|---|"]
    for s in summaries:
        kept = s.kept["of_means"]
        share = "n/a" if kept is None else f"{kept:.1%}"
        if s.kept["of_means_ci"]:
            share += " " + _interval(*s.kept["of_means_ci"], ".1%")
        lines.append(f"| {s.row.name} | {len(s.runs)} | {s.own[0]:+.2f} {_interval(*s.own[1:], '+.2f')} | "
                     f"{s.heldout[0]:+.2f} {_interval(*s.heldout[1:], '+.2f')} | {share} |")
    return "\n".join(lines)


def plot(summaries: list[Summary], random: float, emotion_only: float, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(12, 1.4 + 0.5 * len(summaries)))
    y = np.arange(len(summaries))
    for offset, attr, label, colour in ((-0.15, "own", "own style", "tab:blue"),
                                         (0.15, "heldout", "held-out style", "tab:orange")):
        points = np.array([getattr(s, attr) for s in summaries])
        ax.errorbar(points[:, 0], y + offset, xerr=[points[:, 0] - points[:, 1], points[:, 2] - points[:, 0]],
                    fmt="o", capsize=4, color=colour, label=label)
    ax.axvline(random, color="grey", linestyle=":", linewidth=1, label=f"random {random:+.2f}")
    ax.axvline(emotion_only, color="grey", linestyle="--", linewidth=1,
               label=f"emotion-only {emotion_only:+.2f} (12 m face labels)")
    ax.set_yticks(y, [textwrap.fill(f"{s.row.name.replace('`', '')} (n={len(s.runs)})", 38) for s in summaries],
                  fontsize=7)
    ax.invert_yaxis()
    ax.set(xlabel="greedy return per evaluation run (paper protocol): mean over seeds, 95 % CI",
           title="Visual transfer: own training style against the held-out style")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=7, loc="lower left", framealpha=0.9)
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--record", type=Path, default=RECORD, help="folder of the aggregate files")
    parser.add_argument("--plot", type=Path, help="write the plot here (PNG)")
    parser.add_argument("--reps", type=int, default=2000)
    args = parser.parse_args()
    floors = record_floors(args.record)
    summaries = [summarize(row, args.record, floors.random, args.reps) for row in ROWS]
    print(table(summaries))
    print(f"\nfloors in both styles: random {floors.random:+.2f}, emotion-only {floors.emotion_only:+.2f}")
    if floors.emotion_only_recall is not None:
        print(f"(with the face labels by the detector's recall, the emotion-only policy: "
              f"{floors.emotion_only_recall:+.2f})")
    if args.plot:
        plot(summaries, floors.random, floors.emotion_only, args.plot)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
