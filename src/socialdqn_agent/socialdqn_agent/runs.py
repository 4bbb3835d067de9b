"""Run folders: ``runs/<timestamp>/`` with the config written at start, and a ``runs/latest`` link."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Any

from socialdqn_common.files import atomic_write_text

CONFIG_NAME = "config.yaml"
LOG_NAME = "train_log.csv"
METRICS_NAME = "metrics.json"
STYLE_METRICS = "metrics-{style}.json"  # results in a camera style the run was not trained in
POLICIES = ("greedy", "random", "emotion-only")  # what socialdqn evaluate evaluates; the keys of its metrics
DEFAULT_POLICIES = ("greedy", "random")  # the paper's pair; emotion-only (a floor) on request
REPLAY_PATTERN = "replay-{episode:06d}.npz"  # one per checkpoint, so a kill between writes loses nothing
PLOTS_DIR = "plots"
AGREEMENT_NAME = "agreement-{style}.json"  # socialdqn agreement: decisions against the run's teacher, per style
AGREEMENT_OTHER = "agreement-{style}-vs-{sha256:.12}.json"  # ... against another reference (its checkpoint's digest)
GATE_NAME = "gate.json"  # socialdqn train/distill --min-return: each try's verdict and which try was kept


def agreement_name(style: str, reference_sha256: str, teacher_sha256: str | None) -> str:
    """Against the run's own teacher ``agreement-<style>.json``; against any other reference the name carries
    the start of its checkpoint's sha256, so a comparison with a second reference keeps the first."""
    if reference_sha256 == teacher_sha256:
        return AGREEMENT_NAME.format(style=style)
    return AGREEMENT_OTHER.format(style=style, sha256=reference_sha256)


def metrics_name(style: str, trained_style: str) -> str:
    """``metrics.json`` holds the run's own style, so another style never overwrites those results."""
    return METRICS_NAME if style == trained_style else STYLE_METRICS.format(style=style)


def bags_in_style(config: dict[str, Any], style: str) -> list[str]:
    """The bags a ``train-offline`` run learned from that were recorded in ``style`` (its config's
    ``bag_sources``): evaluated there its return is in-domain, not a measure of transfer. A run that
    records none (online training, or offline before 2026-12-18) has none."""
    return [source["bag"] for source in config.get("bag_sources") or [] if style in source.get("camera_styles", {})]


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None


def new_run_dir(root: str | Path = "runs", link: bool = True) -> Path:
    """A new ``<root>/<timestamp>[-N]`` folder, made by ``mkdir`` itself so that two processes starting in the
    same second get one each; ``latest`` points at it unless ``link`` is false (a gate links its kept try)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path, suffix = root / stamp, 1
    while True:
        try:
            path.mkdir()
            break
        except FileExistsError:
            suffix += 1
            path = root / f"{stamp}-{suffix}"
    if link:
        link_latest(path)
    return path


def link_latest(run_dir: Path) -> None:
    """Point ``<root>/latest`` at the run, replacing the link atomically."""
    link = run_dir.parent / "latest"
    tmp = run_dir.parent / f".latest.{os.getpid()}"
    if tmp.is_symlink() or tmp.exists():
        tmp.unlink()
    tmp.symlink_to(run_dir.name)
    os.replace(tmp, link)


def read_metrics(run_dir: Path, name: str = METRICS_NAME) -> dict[str, Any]:
    path = run_dir / name
    return json.loads(path.read_text()) if path.exists() else {}


def write_metrics(run_dir: Path, metrics: dict[str, Any], name: str = METRICS_NAME) -> None:
    atomic_write_text(run_dir / name, json.dumps(metrics, indent=2, sort_keys=True) + "\n")


def truncate_log(path: Path, fields: list[str], column: str, last: int) -> None:
    """Drop the rows of a run's CSV log whose ``column`` exceeds ``last``: those a killed run wrote after
    the checkpoint it resumes from. Rewritten atomically, so a kill during the rewrite loses nothing."""
    if not path.exists():
        return
    with open(path, newline="") as handle:
        kept = [row for row in csv.DictReader(handle) if int(row[column]) <= last]
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=fields)
    writer.writeheader()
    writer.writerows(kept)
    atomic_write_text(path, text.getvalue())
