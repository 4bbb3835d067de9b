"""Visual transfer: each trained run's greedy return in its training style and in the held-out style.

For every ``NAME=RUN`` given, runs ``socialdqn evaluate RUN --style S`` (the paper's protocol: the
run's runs x steps) in each style asked for, with the random and emotion-only policies as floors,
then prints a Markdown table and writes a bar plot with one standard deviation over the runs.
The share of the in-style advantage over random kept in the held-out style is
``(heldout - random) / (in-style - random)``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import machine, trained_style  # noqa: E402
from socialdqn_agent.runs import POLICIES, metrics_name, read_metrics  # noqa: E402

BIN = Path(sys.executable).parent


def evaluate(run: Path, style: str, seed: int) -> dict:
    argv = [str(BIN / "socialdqn"), "evaluate", str(run), "--style", style, "--seed", str(seed), "--no-progress"]
    for policy in POLICIES:
        argv += ["--policy", policy]
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    return read_metrics(run, metrics_name(style, trained_style(run)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", metavar="NAME=RUN", help="a label and a run folder")
    parser.add_argument("--load", nargs="+", type=Path, default=[], help="results of earlier --json runs to add")
    parser.add_argument("--styles", nargs="+", default=["heldout"], help="styles besides each run's own")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plot", type=Path, default=Path("docs/img/transfer.png"))
    parser.add_argument("--json", type=Path, help="write every result here as well")
    args = parser.parse_args()
    results: dict[str, dict[str, dict]] = {}
    for saved in args.load:
        results.update(json.loads(saved.read_text()))
    for item in args.runs:
        name, _, folder = item.partition("=")
        run = Path(folder).resolve()
        styles = [trained_style(run), *[s for s in args.styles if s != trained_style(run)]]
        results[name] = {style: evaluate(run, style, args.seed) for style in styles}
        print(f"evaluated {name} in {', '.join(styles)}", file=sys.stderr)
    print(f"machine: {machine()}; seed {args.seed}\n")
    print("| run | style | greedy | random | emotion-only | advantage over random kept |")
    print("|---|---|---|---|---|---|")
    for name, by_style in results.items():
        own, *others = by_style
        own_gain = by_style[own]["greedy"]["mean_return"] - by_style[own]["random"]["mean_return"]
        for style in (own, *others):
            m = by_style[style]
            gain = m["greedy"]["mean_return"] - m["random"]["mean_return"]
            kept = "–" if style == own else (f"{100 * gain / own_gain:.0f} %" if own_gain > 0 else "n/a")
            cells = [f"{m[p]['mean_return']:+.2f} ± {m[p]['std_return']:.2f}" for p in POLICIES]
            print(f"| {name} | {style}{' (trained)' if style == own else ''} | {' | '.join(cells)} | {kept} |")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")  # the trained style first, as evaluated
    figure, axis = plt.subplots(figsize=(max(8.0, 0.9 * sum(len(v) for v in results.values())), 4))
    labels, width = [], 0.8 / len(POLICIES)
    bars = [(name, style) for name, by_style in results.items() for style in by_style]
    for k, policy in enumerate(POLICIES):
        means = [results[n][s][policy]["mean_return"] for n, s in bars]
        stds = [results[n][s][policy]["std_return"] for n, s in bars]
        axis.bar([i + k * width for i in range(len(bars))], means, width, yerr=stds, capsize=3, label=policy)
    labels = [f"{n}\n{s}" for n, s in bars]
    axis.set_xticks([i + width for i in range(len(bars))], labels, fontsize=8)
    axis.axhline(0, color="black", linewidth=0.5)
    axis.set_ylabel("return per 500 steps (mean ± sd over runs)")
    axis.set_title("Greedy return in the training style and in the held-out style")
    axis.legend(fontsize=8)
    figure.tight_layout()
    args.plot.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.plot, dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
