"""The share of the in-style advantage kept in another style, with its paired bootstrap CI, for groups on record.

Reads pairs of ``socialdqn aggregate`` outputs, ``DIR/own/aggregate.json`` and ``DIR/heldout/aggregate.json``
(docs/img/transfer-seeds/*), matches their groups by run folders, and computes what ``socialdqn aggregate
--style heldout`` reports today (``aggregate.transfer``), also for files written before it reported the
interval. The files keep only a group's mean random return, which every run is given: that is what
``aggregate`` computes from the runs' own when they are all the same, as they are on one evaluation seed (the
random policy never reads the frames). A group evaluated without the random policy takes ``--random``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from socialdqn_agent.aggregate import Run, transfer


def paired_runs(folder: Path, random_default: float | None) -> list[tuple[dict, list[Run]]]:
    """Each held-out group of ``folder`` with an own-style group of the same run folders, as (group, runs)."""
    own = {tuple(g["runs"]): g for g in json.loads((folder / "own" / "aggregate.json").read_text())["groups"]}
    pairs = []
    for held in json.loads((folder / "heldout" / "aggregate.json").read_text())["groups"]:
        mine = own.get(tuple(held["runs"]))
        if mine is None:
            continue
        random = next((g["random_mean"] for g in (held, mine) if g["random_mean"] is not None), random_default)
        if random is None:
            continue
        pairs.append((held, [Run(path=Path(path), config={}, greedy=heldout, random=random, returns=np.array([]),
                                 by_emotion={}, own=(in_style, random))
                             for path, heldout, in_style in zip(held["runs"], held["greedy_returns"],
                                                                mine["greedy_returns"], strict=True)]))
    return pairs


def row(folder: str, label: str, runs: list[Run], reps: int) -> str:
    result = transfer(runs, reps, 0)
    share = "n/a" if result["of_means"] is None else f"{result['of_means']:.1%}"
    if result["of_means_ci"]:
        share += " [{:.1%}, {:.1%}]".format(*result["of_means_ci"])
    return (f"| {folder} | {label} | {len(runs)} | {result['own_greedy_mean']:+.2f} | "
            f"{np.mean([run.greedy for run in runs]):+.2f} | {share} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="folders with own/ and heldout/ aggregate.json")
    parser.add_argument("--random", type=float, help="the random policy's return where a group has none")
    parser.add_argument("--reps", type=int, default=2000)
    parser.add_argument("--pool", action="append", default=[], metavar="FOLDER=TEXT",
                        help="also pool, as one group, every group of FOLDER whose label contains TEXT (repeatable)")
    args = parser.parse_args()
    print("| folder | group | n | own style | held-out | kept of the means [95 % CI] |")
    print("|---|---|---|---|---|---|")
    for folder in args.folders:
        for held, runs in paired_runs(folder, args.random):
            print(row(folder.name, held["label"], runs, args.reps))
    if args.pool:
        pooled = []
        for item in args.pool:
            folder, text = item.split("=", 1)
            pooled += [run for held, runs in paired_runs(Path(folder), args.random) if text in held["label"]
                       for run in runs]
        print(row("pooled", "; ".join(args.pool), pooled, args.reps))


if __name__ == "__main__":
    main()
