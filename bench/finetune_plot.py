"""Fine-tuning, before and after: each fine-tuned run's greedy return next to that of the run it started from.

``socialdqn train-offline --init RUN`` records the source checkpoint in the new run's ``config.yaml``
(``init.checkpoint``); this reads it back, so only the fine-tuned run folders are given, in groups
(``--group "LABEL=RUN,RUN,..."``), after ``socialdqn evaluate RUN --style S`` has run on both sides.
Prints a Markdown table and draws one line per run from before to after, with the floors.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import run_config, trained_style  # noqa: E402
from socialdqn_agent.runs import metrics_name, read_metrics  # noqa: E402


def greedy(run: Path, style: str) -> dict:
    """The greedy policy's results of ``socialdqn evaluate RUN --style style``."""
    name = metrics_name(style, trained_style(run))
    metrics = read_metrics(run, name)
    if "greedy" not in metrics:
        raise SystemExit(f"{run / name} has no greedy result: run socialdqn evaluate {run} --style {style} first")
    return metrics["greedy"]


def source_run(run: Path) -> Path:
    """The run folder of the checkpoint ``run`` was fine-tuned from (the path ``init`` recorded: a source
    run folder moved since is not found)."""
    init = run_config(run).get("init")
    if not init:
        raise SystemExit(f"{run} was not fine-tuned (its config.yaml records no init)")
    return Path(init["checkpoint"]).parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--group", action="append", required=True, help="LABEL=RUN,RUN,... (fine-tuned run folders)")
    parser.add_argument("--style", default="heldout", help="the style both sides were evaluated in")
    parser.add_argument("--floor", action="append", default=[], help="NAME=VALUE, drawn as a dashed line")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = parser.parse_args()
    groups, protocols = [], set()
    for group in args.group:
        label, _, runs = group.partition("=")
        results = [(greedy(source_run(Path(run)), args.style), greedy(Path(run), args.style))
                   for run in runs.split(",")]
        protocols |= {(side["runs"], side["steps_per_run"]) for pair in results for side in pair}
        groups.append((label, [(before["mean_return"], after["mean_return"]) for before, after in results]))
    print(f"| fine-tuned runs | greedy in `{args.style}`, before → after, per run | mean before → after |")
    print("|---|---|---|")
    for label, pairs in groups:
        each = ", ".join(f"{before:+.2f} → {after:+.2f}" for before, after in pairs)
        mean_before, mean_after = (sum(side) / len(pairs) for side in zip(*pairs, strict=True))
        print(f"| {label} | {each} | {mean_before:+.2f} → {mean_after:+.2f} |")
    figure, axis = plt.subplots(figsize=(1.8 + 1.9 * len(groups), 4.2))
    for index, (_, pairs) in enumerate(groups):
        for before, after in pairs:
            axis.plot([index - 0.2, index + 0.2], [before, after], "-o", color=f"C{index}", alpha=0.8)
    for number, floor in enumerate(args.floor):
        name, _, value = floor.partition("=")
        axis.axhline(float(value), color="grey", linestyle=("--", ":", "-.")[number % 3], label=name)
    axis.set_xticks(range(len(groups)), [label.replace(", ", "\n") for label, _ in groups])
    protocol = " or ".join(f"{runs} x {steps}" for runs, steps in sorted(protocols))
    axis.set_ylabel(f"greedy return in the {args.style} style ({protocol} steps)")
    axis.set_title("fine-tuning: each run before (left) and after (right)")
    if args.floor:
        axis.legend(loc="lower right", fontsize="small")
    figure.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out, dpi=110)
    print(f"plot: {args.out}")


if __name__ == "__main__":
    main()
