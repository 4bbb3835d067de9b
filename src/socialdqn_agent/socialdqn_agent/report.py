"""PNG plots of the paper's figures from a run folder's training log and metrics.

Fig. 7A: return moving average +- std over training. Fig. 7B: the same per emotion group.
Fig. 8: action proportions per emotion group over training. Fig. 9: greedy vs random. Offline and
distilled runs get their own curves instead of the episode plots.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sim_human.tables import EMOTION_GROUPS  # noqa: E402
from socialdqn_common.actions import ACTIONS  # noqa: E402

from socialdqn_agent.runs import LOG_NAME, PLOTS_DIR, read_metrics  # noqa: E402

WINDOW = 100
GROUP_COLOURS = {"neutral": "tab:gray", "positive": "tab:green", "negative": "tab:red"}


def read_log(run_dir: Path, name: str = LOG_NAME) -> list[dict[str, str]]:
    """Rows of a run's CSV log; none when the run has no such log (an offline run has no episodes)."""
    if not (run_dir / name).exists():
        return []
    with open(run_dir / name, newline="") as handle:
        return list(csv.DictReader(handle))


def moving_stats(values: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Trailing moving mean and std (shorter windows at the start)."""
    means, stds = np.empty(len(values)), np.empty(len(values))
    cumsum = np.concatenate(([0.0], np.cumsum(values)))
    cumsq = np.concatenate(([0.0], np.cumsum(values**2)))
    for i in range(len(values)):
        lo = max(0, i + 1 - window)
        n = i + 1 - lo
        mean = (cumsum[i + 1] - cumsum[lo]) / n
        means[i] = mean
        stds[i] = np.sqrt(max(0.0, (cumsq[i + 1] - cumsq[lo]) / n - mean**2))
    return means, stds


def _band(ax, x, values, window, colour, label) -> None:
    mean, std = moving_stats(values, window)
    ax.plot(x, mean, color=colour, label=label, lw=1.2)
    ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.2)


def plot_returns(rows, out: Path, window: int = WINDOW) -> Path:
    returns = np.array([float(r["return"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.6))
    _band(ax, np.arange(1, len(returns) + 1), returns, window, "tab:blue", f"{window}-episode moving average")
    ax.set(xlabel="episode", ylabel="episode return", title="Fig. 7A: return during training")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    return save_figure(fig, out / "fig7a_return.png")


def plot_returns_per_group(rows, out: Path, window: int = WINDOW) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for group in EMOTION_GROUPS:
        chosen = [r for r in rows if r["emotion_group"] == group]
        if chosen:
            values = np.array([float(r["return"]) for r in chosen])
            x = np.array([int(r["episode"]) for r in chosen])
            _band(ax, x, values, window, GROUP_COLOURS[group], group)
    ax.set(xlabel="episode", ylabel="episode return", title="Fig. 7B: return per emotion group")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    return save_figure(fig, out / "fig7b_return_per_group.png")


def plot_action_proportions(rows, out: Path, window: int = WINDOW) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), sharey=True)
    for ax, group in zip(axes, EMOTION_GROUPS, strict=True):
        chosen = [r for r in rows if r["emotion_group"] == group]
        if chosen:
            counts = np.array([[int(r[f"n_{a}"]) for a in ACTIONS] for r in chosen], float)
            x = np.array([int(r["episode"]) for r in chosen])
            kernel = np.ones(min(window, len(chosen)))
            sums = np.stack([np.convolve(counts[:, k], kernel)[: len(chosen)] for k in range(len(ACTIONS))], 1)
            shares = sums / np.maximum(sums.sum(1, keepdims=True), 1)
            ax.stackplot(x, shares.T, labels=ACTIONS, alpha=0.85)
        ax.set(title=f"{group} humans", xlabel="episode", ylim=(0, 1))
    axes[0].set_ylabel("share of actions")
    if rows:
        axes[-1].legend(*axes[0].get_legend_handles_labels(), loc="upper right", fontsize=8)
    fig.suptitle("Fig. 8: action proportions per emotion group during training")
    return save_figure(fig, out / "fig8_actions_per_group.png")


def plot_evaluation(metrics: dict, out: Path) -> Path | None:
    policies = [p for p in ("greedy", "random") if p in metrics]
    if not policies:
        return None
    fig, (ax_r, ax_c) = plt.subplots(1, 2, figsize=(10, 3.6))
    means = [metrics[p]["mean_return"] for p in policies]
    stds = [metrics[p]["std_return"] for p in policies]
    ax_r.bar(policies, means, yerr=stds, capsize=6, color=["tab:blue", "tab:orange"][: len(policies)])
    ax_r.axhline(0, color="black", lw=0.8)
    ax_r.set(ylabel="cumulative reward per run", title=f"Fig. 9A: {metrics[policies[0]]['runs']} runs x "
             f"{metrics[policies[0]]['steps_per_run']} steps")
    keys = ["handshake_success", "handshake_fail", "wave_success", "wave_fail"]
    x = np.arange(len(keys))
    width = 0.8 / len(policies)
    for i, p in enumerate(policies):
        ax_c.bar(x + i * width, [metrics[p][k] for k in keys], width, label=p)
    ax_c.set_xticks(x + width * (len(policies) - 1) / 2, [k.replace("_", "\n") for k in keys])
    ax_c.set(ylabel="count (all runs)", title="Fig. 9B: successes and failures")
    ax_c.legend()
    return save_figure(fig, out / "fig9_greedy_vs_random.png")


def save_figure(fig, path: Path) -> Path:
    """Lay out, write atomically (a temporary file renamed over ``path``) and close a figure."""
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def plot_offline(rows, metrics: dict, out: Path) -> Path:
    """Offline training: TD loss and mean Q over updates, and the dataset's action mix."""
    fig, (ax_loss, ax_actions) = plt.subplots(1, 2, figsize=(10, 3.6))
    updates = [int(r["updates"]) for r in rows]
    lines = ax_loss.plot(updates, [float(r["loss"]) for r in rows], color="tab:blue", label="TD loss")
    ax_loss.set(xlabel="gradient updates", ylabel="loss", title="offline training on recorded bags")
    ax_q = ax_loss.twinx()
    lines += ax_q.plot(updates, [float(r["q_mean"]) for r in rows], color="tab:orange", label="mean Q of the batch")
    ax_q.set_ylabel("mean Q")
    ax_loss.legend(handles=lines, loc="upper left", fontsize=8)
    actions = metrics.get("offline", {}).get("actions", {})
    ax_actions.bar(list(ACTIONS), [actions.get(a, 0) for a in ACTIONS], color="tab:gray")
    ax_actions.set(title=f"dataset: {metrics.get('offline', {}).get('used', 0)} transitions", ylabel="count")
    return save_figure(fig, out / "offline_training.png")


def plot_distill(rows, out: Path) -> Path:
    """Distillation: the student's loss against the teacher's Q-values, and how often their actions agree."""
    fig, ax_loss = plt.subplots(figsize=(7, 3.6))
    steps = [int(r["steps"]) for r in rows]
    taught = [(s, float(r["loss"])) for s, r in zip(steps, rows, strict=True) if r["loss"] and float(r["loss"]) > 0]
    lines = ax_loss.plot([s for s, _ in taught], [v for _, v in taught], color="tab:blue", label="loss (MSE of Q)")
    ax_loss.set(xlabel="environment steps", ylabel="loss", title="distillation into another style")
    if taught:  # a log axis needs positive values; before the first update there are none
        ax_loss.set_yscale("log")
    ax_agree = ax_loss.twinx()
    lines += ax_agree.plot(steps, [float(r["agreement"]) for r in rows], color="tab:green",
                           label="student's greedy action = teacher's")
    ax_agree.set(ylabel="agreement", ylim=(0, 1))
    ax_loss.legend(handles=lines, loc="lower left", fontsize=8)
    return save_figure(fig, out / "distillation.png")


def make_report(run_dir: Path) -> list[Path]:
    from socialdqn_agent.distill import DISTILL_LOG
    from socialdqn_agent.offline import OFFLINE_LOG

    out = run_dir / PLOTS_DIR
    out.mkdir(exist_ok=True)
    rows = read_log(run_dir)
    paths = []
    if rows:
        paths += [plot_returns(rows, out), plot_returns_per_group(rows, out), plot_action_proportions(rows, out)]
    offline_rows = read_log(run_dir, OFFLINE_LOG)
    if offline_rows:
        paths.append(plot_offline(offline_rows, read_metrics(run_dir), out))
    distill_rows = read_log(run_dir, DISTILL_LOG)
    if distill_rows:
        paths.append(plot_distill(distill_rows, out))
    evaluation = plot_evaluation(read_metrics(run_dir), out)
    if evaluation:
        paths.append(evaluation)
    return paths
