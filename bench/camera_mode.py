"""Trained runs with the robot's camera mode: greedy returns with the simulated camera at 640x480 (vga)
against 320x240 (qvga), the mode every run trained in, on the same episodes.

Why: on Pepper perception needs the top camera's 640x480 mode to find faces beyond about 1.7 m
(docs/robot.md), and the agent's frames then come from that stream. ``to_network_frame`` averages a
640x480 frame down to 320x240 before its 198x198 resize, and every style draws the same scene in both
modes, so the network's input differs in how edges are sampled and in the sensor noise of the random
styles, which averaged down is about half as strong. This measures whether that changes a policy's
return. Each evaluation in the mode a run trained in is listed beside the one the run recorded
(``recorded``), a check that the protocol reproduces it. The random and emotion-only floors never
read the frames, so they are the same in both modes. Paired differences get rliable's bootstrap CI
(``socialdqn aggregate``'s). Students distilled from the same teacher in the two modes are also
paired with each other (``by_training``): does training at 640x480 do better there?

    .venv/bin/python bench/camera_mode.py RUN [RUN ...] --out docs/img/camera-mode/results.json
    .venv/bin/python bench/camera_mode.py --from docs/img/camera-mode/results.json \
        --plot docs/img/camera-mode/paired.png
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from _common import machine  # noqa: E402
from socialdqn_agent.aggregate import interval_estimates  # noqa: E402
from socialdqn_agent.evaluate import EvaluationTarget, evaluate_policies, load_target  # noqa: E402
from socialdqn_agent.report import save_figure  # noqa: E402
from socialdqn_common.camera import NAOQI_RESOLUTIONS  # noqa: E402
from socialdqn_common.files import atomic_write_text  # noqa: E402
from tqdm import tqdm  # noqa: E402

MODES = ("qvga", "vga")  # the mode runs trained in, then the robot's perception mode
OWN = "own"


def greedy_return(target: EvaluationTarget, mode: str, seed: int) -> float:
    """The paper protocol's greedy mean return of ``target`` with the camera in ``mode``."""
    _, width, height = NAOQI_RESOLUTIONS[mode]
    target = replace(target, env=replace(target.env, camera_width=width, camera_height=height))
    return evaluate_policies(target, ["greedy"], seed=seed, progress=False)["greedy"]["mean_return"]


def trained_mode(target: EvaluationTarget) -> str:
    """The camera mode the run trained in (its config's camera size)."""
    size = (target.config.env.camera_width, target.config.env.camera_height)
    return next(mode for mode, (_, width, height) in NAOQI_RESOLUTIONS.items() if (width, height) == size)


def teacher_sha256(target: EvaluationTarget) -> str | None:
    """The sha256 of the teacher a distilled run records (None for a run that was not distilled)."""
    teacher = target.config.raw.get("teacher")
    return teacher.get("sha256") if isinstance(teacher, dict) else None


def recorded_return(target: EvaluationTarget) -> float | None:
    """The greedy mean return ``socialdqn evaluate`` recorded for ``target``'s style (in its trained mode)."""
    if not target.metrics_path.exists():
        return None
    return json.loads(target.metrics_path.read_text()).get("greedy", {}).get("mean_return")


def measure(runs: list[Path], styles: list[str], seed: int) -> list[dict[str, Any]]:
    """Every run in every style (OWN: the run's) and mode; each checkpoint is loaded once per style."""
    rows = []
    with tqdm(total=len(runs) * len(styles) * len(MODES), desc="evaluations", unit="eval") as bar:
        for run in runs:
            for style in styles:
                target = load_target(run, None if style == OWN else style, device="cpu")
                trained = trained_mode(target)
                for mode in MODES:
                    row = {"run": str(run.resolve()), "style": style, "mode": mode,
                           "greedy": greedy_return(target, mode, seed), "trained": trained,
                           "teacher": teacher_sha256(target)}
                    if mode == trained:
                        row["recorded"] = recorded_return(target)
                    rows.append(row)
                    bar.update(1)
    return rows


def group(row: dict[str, Any]) -> str:
    """The row's style, and its run's training mode where that is not 320x240 (rows measured before the
    mode was recorded are of runs that all trained at 320x240)."""
    trained = row.get("trained", "qvga")
    return row["style"] if trained == "qvga" else f"{row['style']} (trained at {trained})"


def returns_by_run(rows: list[dict[str, Any]], name: str) -> dict[str, dict[str, float]]:
    """The greedy returns of :func:`group` ``name`` as {run: {mode: return}}: the pairs, whatever the rows' order."""
    by_run: dict[str, dict[str, float]] = {}
    for row in rows:
        if group(row) == name:
            by_run.setdefault(row["run"], {})[row["mode"]] = row["greedy"]
    return by_run


def summary(rows: list[dict[str, Any]], reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Per :func:`group` (style and training mode): each mode's mean and the paired difference vga - qvga,
    with 95 % CIs of the means. Runs are taken in the order of their paths, so the bootstrap (which
    depends on it) does not depend on how the evaluations were split or listed."""
    out = {}
    for style in dict.fromkeys(group(row) for row in rows):
        by_run = returns_by_run(rows, style)
        qvga, vga = np.array([[by_run[run]["qvga"], by_run[run]["vga"]] for run in sorted(by_run)]).T
        entry: dict[str, Any] = {"runs": len(qvga)}
        for name, scores in (("qvga", qvga), ("vga", vga), ("vga_minus_qvga", vga - qvga)):
            points, intervals = interval_estimates(scores, reps, seed)
            entry[name] = {"mean": float(points[0]), "ci": [float(intervals[0, 0]), float(intervals[1, 0])]}
        out[style] = entry
    return out


def by_training(rows: list[dict[str, Any]], reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Per style and evaluated mode: students of one teacher, one trained at qvga and one at vga, paired
    (their difference, vga-trained - qvga-trained, with the 95 % CIs of the means; teachers in sha256
    order). Rows without a teacher or a trained mode (runs measured before they were recorded) pair with
    nothing."""
    returns: dict[tuple[str, str, str, str], float] = {}
    for row in rows:
        if row.get("teacher") and row.get("trained"):
            returns[row["style"], row["mode"], row["teacher"], row["trained"]] = row["greedy"]
    out: dict[str, Any] = {}
    for style, mode in dict.fromkeys((style, mode) for style, mode, _, _ in returns):
        teachers = sorted({t for s, m, t, _ in returns if (s, m) == (style, mode)
                           if all((style, mode, t, trained) in returns for trained in MODES)})
        if not teachers:
            continue
        qvga, vga = np.array([[returns[style, mode, t, trained] for trained in MODES] for t in teachers]).T
        entry: dict[str, Any] = {"pairs": len(teachers)}
        for name, scores in (("qvga_trained", qvga), ("vga_trained", vga), ("vga_minus_qvga_trained", vga - qvga)):
            points, intervals = interval_estimates(scores, reps, seed)
            entry[name] = {"mean": float(points[0]), "ci": [float(intervals[0, 0]), float(intervals[1, 0])]}
        out.setdefault(style, {})[mode] = entry
    return out


def _cell(entry: dict[str, Any]) -> str:
    return f"{entry['mean']:+.2f} [{entry['ci'][0]:+.2f}, {entry['ci'][1]:+.2f}]"


def training_table(result: dict[str, Any]) -> str:
    lines = ["| style | evaluated at | pairs | trained at qvga [95 % CI] | trained at vga [95 % CI] | "
             "vga-trained - qvga-trained, paired [95 % CI] |", "|---|---|---|---|---|---|"]
    for style, modes in result.items():
        for mode, entry in modes.items():
            cells = [_cell(entry[k]) for k in ("qvga_trained", "vga_trained", "vga_minus_qvga_trained")]
            lines.append(f"| {style} | {mode} | {entry['pairs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table(result: dict[str, Any]) -> str:
    lines = ["| style | runs | qvga 320x240 [95 % CI] | vga 640x480 (robot) [95 % CI] | vga - qvga, paired [95 % CI] |",
             "|---|---|---|---|---|"]
    for style, entry in result.items():
        cells = [_cell(entry[k]) for k in ("qvga", "vga", "vga_minus_qvga")]
        lines.append(f"| {style} | {entry['runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    """One panel per :func:`group`: each run's greedy return in both modes, joined, so a pair's change shows."""
    styles = list(dict.fromkeys(group(row) for row in rows))
    fig, axes = plt.subplots(1, len(styles), figsize=(4 * len(styles), 3.6), sharey=True, squeeze=False)
    for axis, style in zip(axes[0], styles, strict=True):
        by_run = returns_by_run(rows, style)
        for modes in by_run.values():
            axis.plot([0, 1], [modes[mode] for mode in MODES], marker="o", color="tab:blue", alpha=0.7)
        axis.set_xticks([0, 1], ["qvga 320x240", "vga 640x480\n(robot)"])
        axis.set_xlim(-0.3, 1.3)
        axis.set_title(f"{style}, {len(by_run)} runs")
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("greedy mean return (5 x 500 steps)")
    return save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="*", type=Path, help="run folders (each evaluated in every style and mode)")
    parser.add_argument("--from", dest="saved", type=Path, help="summarize the evaluations of an earlier --out")
    parser.add_argument("--plot", type=Path, help="draw each run's pair of returns here (PNG)")
    parser.add_argument("--style", action="append", dest="styles",
                        help=f"camera style (repeatable; '{OWN}': each run's own; default {OWN} and heldout)")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (socialdqn evaluate's default: 0)")
    parser.add_argument("--out", type=Path, help="write every evaluation and the summary here (JSON)")
    args = parser.parse_args()
    if bool(args.runs) == bool(args.saved):
        parser.error("give run folders to evaluate, or --from an earlier --out")
    if args.saved:  # the evaluations and where they ran, as saved
        record = json.loads(args.saved.read_text())
    else:
        record = {"machine": machine(), "seed": args.seed,
                  "rows": measure(args.runs, args.styles or [OWN, "heldout"], args.seed)}
    print(f"machine: {record.get('machine')}")
    record["summary"] = summary(record["rows"])
    print(table(record["summary"]))
    record["by_training"] = by_training(record["rows"])
    if record["by_training"]:
        print(training_table(record["by_training"]))
    if args.plot:
        print(f"plot: {plot(record['rows'], args.plot)}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
