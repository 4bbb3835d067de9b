"""``socialdqn aggregate RUNS...``: multi-seed statistics of evaluated run folders.

One training seed says little about a configuration; following Agarwal et al. (2021, rliable) the runs are
grouped by configuration and each group reports the mean and the interquartile mean (IQM) of the per-seed
greedy returns with stratified-bootstrap 95 % confidence intervals, and IQM learning curves with bands.
``--style`` aggregates the evaluations in another camera style (``socialdqn evaluate RUN --style S``) instead,
with the share of each run's in-style advantage over random that survives there (visual transfer), and of the
group's means with a paired bootstrap CI over seeds. A style's
evaluation without the random policy takes the in-style one: that policy never reads the frames, so with the
same world and seeds its return is the same in every style.
"""

from __future__ import annotations

import csv
import json
import textwrap
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.stats  # noqa: E402
import yaml  # noqa: E402
from arch.bootstrap import IIDBootstrap  # noqa: E402
from rliable import library as rly  # noqa: E402
from rliable import metrics  # noqa: E402
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES
from socialdqn_common.files import atomic_write_text
from tqdm import tqdm  # noqa: E402

from socialdqn_agent.config import TrainConfig
from socialdqn_agent.metrics import share_kept
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.report import moving_stats, save_figure  # noqa: E402
from socialdqn_agent.runs import CONFIG_NAME, LOG_NAME, METRICS_NAME, POLICIES, bags_in_style, metrics_name  # noqa: E402

# vary between seeds of one configuration and change nothing learned, or (a distilled run's teacher file) are
# each seed's own: the teacher's seed goes with the student's, its style stays in the identity
# bag_sources and learned_from: what train-offline read off its bags and its --init source, which "bags"
# and "init" already name
IGNORED_KEYS = ("seed", "git_commit", "device", "teacher.checkpoint", "teacher.sha256", "bag_sources")
IGNORED_SECTIONS = ("learned_from.",)
CONFIDENCE = 0.95
CURVE_POINTS = 50


class AggregateError(ValueError):
    """A run folder that cannot be aggregated, with the folder and the reason."""


@dataclass(frozen=True)
class Run:
    path: Path
    config: dict[str, Any]
    greedy: float
    random: float | None
    returns: np.ndarray  # per training episode; empty when the run has no training log (offline)
    by_emotion: dict[str, Any]  # the greedy evaluation's actions and mean rewards per observed class ({} if absent)
    emotion_only: float | None = None  # the emotion-only floor, where evaluated
    own: tuple[float, float] | None = None  # greedy and random in the trained style, when aggregating another one

    @property
    def kept(self) -> float | None:
        """The share of the in-style advantage over random kept in the aggregated style (None if none to keep)."""
        if self.own is None or self.random is None:
            return None
        return share_kept(self.greedy, self.random, *self.own)

    @property
    def seed(self) -> Any:
        return self.config.get("seed")


@dataclass
class Group:
    label: str
    runs: list[Run]
    differs: dict[str, Any]  # the config values that set it apart from the others


def _read_yaml(path: Path, run: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise AggregateError(f"{run}: cannot read {path.name}: {error}") from error
    if not isinstance(data, dict):
        raise AggregateError(f"{run}: {path.name} is not a mapping")
    return data


def _read_returns(path: Path, run: Path) -> np.ndarray:
    if not path.exists():
        return np.empty(0)
    try:
        with open(path, newline="") as handle:
            return np.array([float(row["return"]) for row in csv.DictReader(handle)], float)
    except (OSError, KeyError, TypeError, ValueError) as error:
        raise AggregateError(f"{run}: cannot read {path.name}: {error!r}") from error


def _resolved(config: dict[str, Any], run: Path) -> dict[str, Any]:
    """The config with every section as training read it (defaults filled in, the world it was trained
    in), so runs that spell one configuration differently, e.g. from before a field existed, group together.
    The ``distill`` section counts only for a distilled run (one with a ``teacher``): any other run records
    it without using it."""
    try:
        read = TrainConfig.from_dict(config)
    except ConfigError as error:
        raise AggregateError(f"{run}: {CONFIG_NAME} is not a usable training config: {error}") from error
    sections = {"env": read.env.to_dict(), "rewards": asdict(read.rewards), "learner": asdict(read.learner),
                "replay": asdict(read.replay), "updates": asdict(read.updates), "exploration": asdict(read.exploration),
                "evaluation": asdict(read.evaluation), "offline": asdict(read.offline)}
    resolved = {**config, **sections, "preset": read.preset, "social": read.social, "episodes": read.episodes,
                "checkpoint_every": read.checkpoint_every}
    if "teacher" in config:
        resolved["distill"] = asdict(read.distill)
    else:
        resolved.pop("distill", None)
    return resolved


def _read_evaluation(run: Path, name: str, given: Path, command: str) -> dict[str, Any]:
    path = run / name
    try:
        evaluation = json.loads(path.read_text()) if path.exists() else {}
    except (OSError, ValueError) as error:
        raise AggregateError(f"{given}: cannot read {name}: {error}") from error
    if not isinstance(evaluation, dict) or not isinstance(evaluation.get("greedy"), dict):
        raise AggregateError(f"{given}: no greedy evaluation in {name}; run `{command}`")
    return evaluation


def _mean_return(evaluation: dict[str, Any], policy: str, name: str, given: Path) -> float | None:
    entry = evaluation.get(policy)
    if not isinstance(entry, dict):
        return None
    try:
        return float(entry["mean_return"])
    except (KeyError, TypeError, ValueError) as error:
        raise AggregateError(f"{given}: {name}'s {policy} has no usable mean_return: {error!r}") from error


def load_run(path: str | Path, style: str | None = None) -> Run:
    """A run folder's config, greedy (random, emotion-only) evaluation and training returns; refused if not
    evaluated. With ``style`` other than the trained one, the evaluation in that style, and the own style's
    greedy and random for the share kept."""
    given = Path(path)
    run = given.resolve()
    if not run.is_dir():
        raise AggregateError(f"{given}: no such run folder")
    if not (run / CONFIG_NAME).exists():
        raise AggregateError(f"{given}: no {CONFIG_NAME}; not a folder written by socialdqn train")
    config = _read_yaml(run / CONFIG_NAME, given)
    config = _resolved(config, given)
    trained = config["env"]["camera_style"]
    name = metrics_name(style or trained, trained)
    command = f"socialdqn evaluate {given}"
    evaluation = _read_evaluation(run, name, given, command if name == METRICS_NAME else f"{command} --style {style}")
    own = None
    if name != METRICS_NAME:
        in_style = _read_evaluation(run, METRICS_NAME, given, command)
        own_random = _mean_return(in_style, "random", METRICS_NAME, given)
        own = None if own_random is None else (_mean_return(in_style, "greedy", METRICS_NAME, given), own_random)
    by_emotion = evaluation["greedy"].get("by_emotion") or {}
    greedy, random, emotion_only = (_mean_return(evaluation, policy, name, given) for policy in POLICIES)
    if random is None and own is not None:
        random = own[1]  # the random policy never reads the frames: in every style the same world, seeds, return
    if style is not None and bags_in_style(config, style):
        own = None  # trained on bags of this style: in-domain, no share of a transfer to keep
    return Run(run, config, greedy, random, _read_returns(run / LOG_NAME, given),
               by_emotion if isinstance(by_emotion, dict) else {}, emotion_only, own)


def flatten(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"env": {"camera_style": "flat"}}`` as ``{"env.camera_style": "flat"}``; lists stay leaves."""
    flat = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _ignored(key: str) -> bool:
    """Whether a flattened config key leaves a run's group (and its label) as it is."""
    return key in IGNORED_KEYS or key.startswith(IGNORED_SECTIONS)


def _identity(run: Run) -> str:
    settings = {k: v for k, v in flatten(run.config).items() if not _ignored(k)}
    return json.dumps(settings, sort_keys=True, default=str)


def _refuse_repeats(members: list[Run], key: Callable[[Run], Any], message: Callable[[Run, Run], str]) -> None:
    """Refuse a group in which two runs share ``key`` (None: the run has none to share)."""
    first: dict[Any, Run] = {}
    for run in members:
        value = key(run)
        if value is None:
            continue
        if value in first:
            raise AggregateError(message(run, first[value]))
        first[value] = run


def group_runs(runs: list[Run]) -> list[Group]:
    """Runs with the same config apart from seed, git commit and device, in order of first appearance."""
    by_identity: dict[str, list[Run]] = {}
    for run in runs:
        by_identity.setdefault(_identity(run), []).append(run)
    for members in by_identity.values():
        _refuse_repeats(members, lambda run: (run.seed,), lambda run, first: (
            f"{run.path}: same config and seed {run.seed} as {first.path}; a group's runs must be distinct seeds"))
        # students of one teacher are not independent seeds of the configuration
        _refuse_repeats(members, lambda run: (run.config.get("teacher") or {}).get("sha256"), lambda run, first: (
            f"{run.path}: the same teacher (sha256 {run.config['teacher']['sha256']}) as {first.path}; "
            "a group's distilled runs must have distinct teachers"))
    settings = [flatten(members[0].config) for members in by_identity.values()]
    keys = sorted(k for k in {k for s in settings for k in s} - {"preset"} if not _ignored(k))
    differing = [k for k in keys if len({json.dumps(s.get(k, "unset"), default=str) for s in settings}) > 1]
    groups = []
    for members, flat in zip(by_identity.values(), settings, strict=True):
        differs = {k: flat.get(k, "unset") for k in differing}
        groups.append(Group(_label(str(flat.get("preset", "custom")), flat, differing, settings), members, differs))
    return groups


def _label(preset: str, flat: dict[str, Any], differing: list[str], settings: list[dict[str, Any]]) -> str:
    """The preset and what sets the group apart, short: a section the group lacks (e.g. a trained run's
    ``teacher``) once as ``section=unset``; of a section it has, the keys whose values differ among the groups
    that have them, or else its first differing key, so that having the section shows."""
    parts, shown_sections = [], set()
    for key in differing:
        section = key.split(".", 1)[0]
        if key not in flat:
            if section not in shown_sections:
                parts.append(f"{section}=unset")
                shown_sections.add(section)
            continue
        present = {json.dumps(s[key], default=str) for s in settings if key in s}
        if len(present) > 1:
            parts.append(f"{key}={flat[key]}")
            shown_sections.add(section)
    for key in differing:  # a section only some groups have, none of whose values differ among them
        section = key.split(".", 1)[0]
        if key in flat and section not in shown_sections:
            parts.append(f"{key}={flat[key]}")
            shown_sections.add(section)
    return " ".join([preset, *parts])


def _bootstrap(scores: np.ndarray, func: Callable[[np.ndarray], np.ndarray], reps: int,
               seed: int) -> tuple[np.ndarray, np.ndarray]:
    """rliable's point estimates and stratified-bootstrap CIs (lower row, upper row) of scores (runs x 1 task x ...).

    Each call gets its own random state from ``seed``, so a group's interval does not depend on the other groups.
    """
    saved = np.random.get_state()
    np.random.seed(seed)  # rliable 1.2.0's StratifiedBootstrap resamples with np.random.choice, not random_state
    try:
        with warnings.catch_warnings():  # arch would rather have a Generator than rliable's RandomState
            warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
            points, intervals = rly.get_interval_estimates({"runs": scores}, func, reps=reps,
                                                           confidence_interval_size=CONFIDENCE,
                                                           random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(saved)
    return points["runs"], intervals["runs"]


def _mean_and_iqm(scores: np.ndarray) -> np.ndarray:
    return np.array([metrics.aggregate_mean(scores), metrics.aggregate_iqm(scores)])


def _iqm_per_point(scores: np.ndarray) -> np.ndarray:
    """``metrics.aggregate_iqm`` of each curve point at once (one task), 50 times faster than a loop over points."""
    return scipy.stats.trim_mean(scores.reshape(len(scores), -1), proportiontocut=0.25, axis=0)


def interval_estimates(scores: np.ndarray, reps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and IQM of per-run scores, and their CIs: a 2 x 2 array (lower/upper x mean/IQM)."""
    return _bootstrap(np.asarray(scores, float).reshape(-1, 1), _mean_and_iqm, reps, seed)


def learning_curve(runs: list[Run], window: int, reps: int, seed: int) -> dict[str, Any] | None:
    """IQM over seeds of the smoothed episode return at ~50 episodes, cut to the group's shortest run."""
    logged = [run.returns for run in runs if len(run.returns)]
    if not logged:
        return None
    length = min(len(r) for r in logged)
    at = np.unique(np.linspace(0, length - 1, min(CURVE_POINTS, length)).round().astype(int))
    smoothed = np.stack([moving_stats(r[:length], window)[0][at] for r in logged])  # (runs, points)
    points, intervals = _bootstrap(smoothed[:, None, :], _iqm_per_point, reps, seed)
    return {"runs": len(logged), "episodes": (at + 1).tolist(), "iqm": points.tolist(),
            "ci_low": intervals[0].tolist(), "ci_high": intervals[1].tolist()}


def emotion_profile(runs: list[Run]) -> dict[str, Any] | None:
    """The greedy policy per observed emotion class, averaged over seeds (the paper's Fig. 8 and its
    no-face share): each class's share of the decisions, its action mix, and the share of its
    handshakes that succeeded, recovered from their mean reward r as (r - hs_fail) / (hs_success - hs_fail)."""
    profiled = [run for run in runs if run.by_emotion]
    if not profiled:
        return None
    found = {name for run in profiled for name in run.by_emotion}
    known = next((names for names in CLASS_NAMES.values() if set(names) == found), None)
    classes = list(known) if known else sorted(found)
    per_class: dict[str, Any] = {}
    for name in classes:
        shares, mixes, successes = [], [], []
        for run in profiled:
            counts = {a: int(n) for a, n in run.by_emotion.get(name, {}).get("actions", {}).items()}
            total = sum(sum(int(n) for n in c["actions"].values()) for c in run.by_emotion.values())
            in_class = sum(counts.values())
            shares.append(in_class / total if total else 0.0)
            if in_class:
                mixes.append({a: n / in_class for a, n in counts.items()})
            mean = run.by_emotion[name].get("mean_reward", {}).get("handshake") if name in run.by_emotion else None
            if mean is not None:
                rewards = run.config["rewards"]
                successes.append((mean - rewards["hs_fail"]) / (rewards["hs_success"] - rewards["hs_fail"]))
        actions = [a for a in ACTIONS if any(a in mix for mix in mixes)]
        per_class[name] = {
            "decisions": float(np.mean(shares)), "decisions_range": [float(min(shares)), float(max(shares))],
            "actions": {a: float(np.mean([m.get(a, 0.0) for m in mixes])) for a in actions},
            "handshake_success": float(np.mean(successes)) if successes else None,
            "handshake_seeds": len(successes)}
    return {"runs": len(profiled), "classes": per_class}


def compare(first: dict[str, Any], second: dict[str, Any]) -> str:
    """Whether two groups' IQM confidence intervals are apart; a single run has no interval to compare."""
    if min(first["n"], second["n"]) < 2:
        return "no comparison: a group with one run has no interval"
    (lo1, hi1), (lo2, hi2) = first["iqm"]["ci"], second["iqm"]["ci"]
    return "intervals overlap" if lo1 <= hi2 and lo2 <= hi1 else "intervals separate"


def _mean_of(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def _kept_of_means(gains: np.ndarray) -> np.ndarray:
    """The share kept of the means, from (runs x 2) advantages over random: (this style, in-style)."""
    return np.array([gains[:, 0].mean() / gains[:, 1].mean()])


def transfer(runs: list[Run], reps: int, seed: int) -> dict[str, Any] | None:
    """Per seed, and of the group's means, the share of the in-style advantage over random kept (None in-style).

    The share of the means gets a bootstrap CI over seeds, each seed's two advantages resampled together
    (it is a ratio of paired means), where there are two seeds or more and every one has an in-style advantage.
    """
    compared = [run for run in runs if run.own is not None and run.random is not None]
    if not compared:
        return None
    gains = np.array([[run.greedy - run.random, run.own[0] - run.own[1]] for run in compared])
    own_gain, gain = float(gains[:, 1].mean()), float(gains[:, 0].mean())
    interval = None
    if len(compared) >= 2 and (gains[:, 1] > 0).all():  # rliable's stratified bootstrap would split the pairs
        low, high = IIDBootstrap(gains, seed=np.random.default_rng(seed)).conf_int(
            _kept_of_means, reps=reps, method="percentile", size=CONFIDENCE)[:, 0]
        interval = [float(low), float(high)]
    return {"per_seed": [run.kept for run in runs], "of_means": gain / own_gain if own_gain > 0 else None,
            "of_means_ci": interval, "own_greedy_mean": float(np.mean([run.own[0] for run in compared]))}


def aggregate(paths: list[str | Path], *, style: str | None = None, seed: int = 0, reps: int = 2000,
              window: int = 50, progress: bool = False) -> dict[str, Any]:
    """The statistics of all groups as plain numbers (what aggregate.json holds)."""
    runs, seen = [], set()
    for path in paths:
        run = load_run(path, style)
        if run.path not in seen:  # runs/latest and the folder it points at are one run
            seen.add(run.path)
            runs.append(run)
    groups = group_runs(runs)
    results = []
    for group in tqdm(groups, desc="bootstrap", unit="group", disable=not progress):
        scores = np.array([run.greedy for run in group.runs])
        points, intervals = interval_estimates(scores, reps, seed)
        randoms = [run.random for run in group.runs if run.random is not None]
        results.append({
            "label": group.label,
            "differs": group.differs,
            "n": len(group.runs),
            "runs": [str(run.path) for run in group.runs],
            "seeds": [run.seed for run in group.runs],
            "greedy_returns": scores.tolist(),
            "mean": {"point": float(points[0]), "ci": [float(intervals[0, 0]), float(intervals[1, 0])]},
            "iqm": {"point": float(points[1]), "ci": [float(intervals[0, 1]), float(intervals[1, 1])]},
            "random_mean": float(np.mean(randoms)) if randoms else None,
            "random_runs": len(randoms),
            "emotion_only_mean": _mean_of([run.emotion_only for run in group.runs]),
            "transfer": transfer(group.runs, reps, seed),
            "curve": learning_curve(group.runs, window, reps, seed),
            "by_emotion": emotion_profile(group.runs),
        })
    return {"style": style, "seed": seed, "reps": reps, "confidence": CONFIDENCE, "window": window, "groups": results,
            "comparison": compare(*results) if len(results) == 2 else None}


def _estimate(stat: dict[str, Any], n: int) -> str:
    if n < 2:
        return f"{stat['point']:.2f} (n=1: no interval)"
    low, high = stat["ci"]
    return f"{stat['point']:.2f} [{low:.2f}, {high:.2f}]"


def format_table(result: dict[str, Any]) -> str:
    """The Markdown table, and for two groups whether their IQM intervals separate."""
    ci = f"[{CONFIDENCE:.0%} CI]"
    lines = [f"| group | n | seeds | greedy mean {ci} | greedy IQM {ci} | random mean | emotion-only mean |",
             "|---|---|---|---|---|---|---|"]
    for g in result["groups"]:
        floors = ["-" if g[key] is None else f"{g[key]:.2f}" for key in ("random_mean", "emotion_only_mean")]
        lines.append(f"| {g['label']} | {g['n']} | {', '.join(map(str, g['seeds']))} | {_estimate(g['mean'], g['n'])} "
                     f"| {_estimate(g['iqm'], g['n'])} | {' | '.join(floors)} |")
    lines.append("")
    where = f"evaluated in the {result['style']} style" if result.get("style") else "evaluated in each run's own style"
    lines.append(f"Per-seed greedy mean_return, {where}; stratified bootstrap (rliable), {result['reps']} reps, "
                 f"seed {result['seed']}.")
    for g in result["groups"]:
        kept = g.get("transfer")
        if kept:
            share = "n/a (no in-style advantage)" if kept["of_means"] is None else f"{kept['of_means']:.0%}"
            if kept.get("of_means_ci"):
                share += " [{:.0%}, {:.0%}]".format(*kept["of_means_ci"])
            seeds = ", ".join("n/a" if k is None else f"{k:.0%}" for k in kept["per_seed"])
            lines.append(f"Advantage over random kept, {g['label']}: {share} of the group means (per seed: {seeds}).")
    if result["comparison"]:
        first, second = result["groups"]
        lines.append(f"IQM: {first['label']} vs {second['label']}: {result['comparison']}.")
    profiles = [g for g in result["groups"] if g.get("by_emotion")]
    if profiles:
        lines += ["", "Greedy policy per observed emotion (mean over seeds; decisions: share of all steps, "
                  "range over seeds):", "",
                  "| group | emotion | decisions | action mix | handshake success |", "|---|---|---|---|---|"]
        for g in profiles:
            for name, c in g["by_emotion"]["classes"].items():
                mix = " / ".join(f"{a} {share:.0%}" for a, share in c["actions"].items())
                low, high = c["decisions_range"]
                success = "-" if c["handshake_success"] is None else \
                    f"{c['handshake_success']:.0%} ({c['handshake_seeds']} seeds)"
                lines.append(f"| {g['label']} | {name} | {c['decisions']:.0%} ({low:.0%}-{high:.0%}) | {mix} "
                             f"| {success} |")
    return "\n".join(lines) + "\n"


def plot_intervals(result: dict[str, Any], path: Path) -> Path:
    groups = result["groups"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 1.4 + 0.75 * len(groups)), sharey=True)
    y = np.arange(len(groups))
    where = f" ({result['style']} style)" if result.get("style") else ""
    for ax, stat, title in zip(axes, ("mean", "iqm"), ("mean", "IQM"), strict=True):
        points = np.array([g[stat]["point"] for g in groups])
        low, high = np.array([g[stat]["ci"] for g in groups]).T
        ax.errorbar(points, y, xerr=[points - low, high - points], fmt="o", capsize=5, color="tab:blue")
        ax.set(title=f"greedy {title}{where}, {CONFIDENCE:.0%} CI", xlabel="return per evaluation run")
        ax.grid(alpha=0.3, axis="x")
        for key, name, line in (("random_mean", "random", ":"), ("emotion_only_mean", "emotion-only", "--")):
            for value in sorted({g[key] for g in groups if g.get(key) is not None}):  # the floors evaluated
                ax.axvline(value, color="grey", linestyle=line, linewidth=1, label=f"{name} {value:+.2f}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best", framealpha=0.9)
    axes[0].set_yticks(y, [textwrap.fill(f"{g['label']} (n={g['n']})", 34) for g in groups], fontsize=8)
    axes[0].invert_yaxis()
    return save_figure(fig, path)


def plot_curves(result: dict[str, Any], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for g in result["groups"]:
        curve = g["curve"]
        if curve:
            line = ax.plot(curve["episodes"], curve["iqm"], lw=1.4, label=f"{g['label']} (n={curve['runs']})")[0]
            ax.fill_between(curve["episodes"], curve["ci_low"], curve["ci_high"], color=line.get_color(), alpha=0.2)
    ax.set(xlabel="episode", ylabel=f"return, {result['window']}-episode mean",
           title=f"training: IQM over seeds, {CONFIDENCE:.0%} bootstrap band")
    if ax.lines:
        ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def write_outputs(result: dict[str, Any], out: Path) -> list[Path]:
    """aggregate.json, aggregate.md, intervals.png and curves.png in ``out``, each written atomically."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "aggregate.json", json.dumps(result, indent=2, default=str) + "\n")
    atomic_write_text(out / "aggregate.md", format_table(result))
    return [out / "aggregate.json", out / "aggregate.md", plot_intervals(result, out / "intervals.png"),
            plot_curves(result, out / "curves.png")]
