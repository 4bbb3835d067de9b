"""Decisions across renderers over seeds: each run's comparison with its teacher (``agreement-<style>.json``),
or with itself, as ``socialdqn agreement`` wrote it, one row per run, then the mean agreement and its margin
over the emotion-only floor with 95 % bootstrap intervals over runs (arch's ``IIDBootstrap``, percentile; each
run's two shares resampled together, as ``socialdqn aggregate`` pairs a run's two returns). Markdown, for
docs/transfer.md."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from arch.bootstrap import IIDBootstrap
from socialdqn_agent.agreement import recorded_teacher
from socialdqn_agent.checkpoint import CheckpointError, file_sha256, resolve_checkpoint
from socialdqn_agent.evaluate import load_target
from socialdqn_agent.runs import AGREEMENT_NAME, agreement_name


def read(run: Path, style: str, against_itself: bool) -> dict:
    """The run's comparison with its teacher, or (``against_itself``) with its own checkpoint, refused if the
    file holds a comparison with another reference (files before 2026-12-17 shared one name)."""
    if against_itself:
        try:
            expected = file_sha256(resolve_checkpoint(run))
        except CheckpointError as error:
            raise SystemExit(f"{run}: {error}") from None
        path = run / agreement_name(style, expected, None)
        command = f"socialdqn agreement {run} --style {style} --reference {run}"
    else:
        teacher = recorded_teacher(load_target(run, style))
        if teacher is None:
            raise SystemExit(f"{run}: records no teacher; for a comparison with itself use --itself")
        expected, path = teacher["sha256"], run / AGREEMENT_NAME.format(style=style)
        command = f"socialdqn agreement {run} --style {style}"
    if not path.is_file():
        raise SystemExit(f"{path}: missing; run {command} first")
    result = json.loads(path.read_text())
    if result["reference"]["sha256"] != expected:
        raise SystemExit(f"{path}: a comparison with {result['reference']['checkpoint']}, not the expected "
                         f"reference; run {command} again")
    return result


def interval(values: np.ndarray, reps: int, sign: str = "") -> str:
    """The mean and its 95 % percentile bootstrap interval, as percentages (``sign="+"`` for differences)."""
    low, high = IIDBootstrap(values, seed=np.random.default_rng(0)).conf_int(np.mean, reps=reps,
                                                                              method="percentile").ravel()
    return f"{np.mean(values):{sign}.1%} [{low:{sign}.1%}, {high:{sign}.1%}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path, help="run folders")
    parser.add_argument("--style", required=True, help="the style the runs were shown")
    parser.add_argument("--itself", action="store_true",
                        help="each run compared with itself (--reference the run) rather than with its teacher")
    parser.add_argument("--reps", type=int, default=2000)
    args = parser.parse_args()
    results = [read(run.resolve(), args.style, args.itself) for run in args.runs]
    print("| run | states | same action as the reference | emotion-only | margin |")
    print("|---|---|---|---|---|")
    for run, result in zip(args.runs, results, strict=True):
        margin = result["agreement"] - result["emotion_only_agreement"]
        print(f"| {run} | {result['states']} | {result['agreement']:.1%} | {result['emotion_only_agreement']:.1%} | "
              f"{margin:+.1%} |")
    agreement = np.array([r["agreement"] for r in results])
    floor = np.array([r["emotion_only_agreement"] for r in results])
    print(f"\n{len(results)} runs: agreement {interval(agreement, args.reps)}, "
          f"emotion-only {interval(floor, args.reps)}, margin {interval(agreement - floor, args.reps, '+')}")


if __name__ == "__main__":
    main()
