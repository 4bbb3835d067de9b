"""Scoring the referee study (``socialdqn referee score``): the paper's Table 2 from the answers.

The rules are those of docs/referee-study.md: ground truth is the referees' majority vote, a tie
goes to the tied action first in ACTIONS order (so it favours no policy and reproduces the paper's
scenario 7), scenarios nobody answered are left out and counted, and per-action metrics are
one-vs-rest with undefined precision/recall counted as 0 (scikit-learn's ``zero_division=0``).
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from socialdqn_common.actions import ACTIONS  # noqa: E402

from socialdqn_referee.errors import StudyError
from socialdqn_referee.study import (
    ANSWERS_FORMAT,
    REFEREE_NAME,
    check_action,
    load_manifest,
    read_json,
    write_atomic,
)

SCORES_FORMAT = "socialdqn-referee-scores/1"
METRICS = ("accuracy", "precision", "recall", "f1")
CSV_HEADER = ("policy", "action", *METRICS)
Votes = Mapping[str, Sequence[str]]


# --- loading ---
def _check_answer(answer: Any, action: str, path: Path, where: str) -> str:
    """The vote of one answer, after checking it agrees with acceptable/better/shown when they are given,
    and that the action it judged (``shown``) is the one this study shows (``action``)."""
    if not isinstance(answer, dict):
        raise StudyError(f"{path}: {where} must be an object")
    vote = answer.get("vote")
    check_action(vote, path, f"{where}.vote")
    acceptable, shown, better = answer.get("acceptable"), answer.get("shown"), answer.get("better")
    if shown is not None and shown != action:  # same name and ids, another export: other scenarios
        raise StudyError(f"{path}: {where} judged the action {shown!r}, but this study shows {action!r} there: "
                         f"the answers belong to another study of the same name")
    if acceptable is True and shown is not None and vote != shown:
        raise StudyError(f"{path}: {where} is acceptable, so vote {vote!r} should be the shown action {shown!r}")
    if acceptable is False and (better != vote or better == shown):
        raise StudyError(f"{path}: {where} is not acceptable, so better ({better!r}) should be the vote ({vote!r}) "
                         f"and differ from the shown action ({shown!r})")
    return vote


def load_answers(answers_dir: Path | str, manifest: Mapping[str, Any]) -> dict[str, dict[str, str]]:
    """``{referee: {scenario_id: vote}}`` for every ``<referee>.json``; a file with no answers maps to ``{}``.

    The manifest is needed to reject votes on scenarios the study does not have, or that judged
    another action than it shows (a file from another study would otherwise be scored silently). A
    missing folder means nobody has answered yet.
    """
    folder = Path(answers_dir)
    shown = {scenario["id"]: scenario["action"] for scenario in manifest["scenarios"]}
    study = manifest.get("name")
    referees: dict[str, dict[str, str]] = {}
    paths = sorted(folder.glob("*.json")) if folder.is_dir() else []
    for path in paths:
        if path.name.startswith("."):  # a temporary file of an atomic write
            continue
        data = read_json(path)
        if data.get("format") != ANSWERS_FORMAT:
            raise StudyError(f"{path}: format is {data.get('format')!r}, expected {ANSWERS_FORMAT!r}")
        referee = data.get("referee")
        if not isinstance(referee, str) or not REFEREE_NAME.fullmatch(referee):
            raise StudyError(f"{path}: referee is {referee!r}, which does not match {REFEREE_NAME.pattern}")
        if referee != path.stem:
            raise StudyError(f"{path}: referee is {referee!r} but the file is named for {path.stem!r}")
        if study is not None and data.get("study", study) != study:
            raise StudyError(f"{path}: study is {data.get('study')!r}, but this study is {study!r}")
        answers = data.get("answers", {})
        if not isinstance(answers, dict):
            raise StudyError(f"{path}: answers must be an object")
        votes: dict[str, str] = {}
        for sid, answer in answers.items():
            if sid not in shown:
                raise StudyError(f"{path}: answers has scenario id {sid!r}, which is not in the manifest")
            votes[sid] = _check_answer(answer, shown[sid], path, f"answers[{sid!r}]")
        referees[referee] = votes
    return referees


# --- ground truth and metrics ---
def ground_truth(votes_per_scenario: Votes) -> tuple[dict[str, str], list[str]]:
    """Majority vote per scenario and the tied scenarios; ties go to the first tied action in ACTIONS order.

    Scenarios with no votes are left out of the truth (the caller reports them as unanswered).
    """
    truth: dict[str, str] = {}
    tied: list[str] = []
    for sid, votes in votes_per_scenario.items():
        if not votes:
            continue
        counts = Counter(votes)
        for vote in counts:
            if vote not in ACTIONS:
                raise ValueError(f"scenario {sid}: vote {vote!r} is not one of {', '.join(ACTIONS)}")
        top = max(counts.values())
        leaders = [action for action in ACTIONS if counts[action] == top]
        truth[sid] = leaders[0]
        if len(leaders) > 1:
            tied.append(sid)
    return truth, tied


def _percent(numerator: int, denominator: int) -> tuple[float, bool]:
    """``(value %, undefined)``: a zero denominator counts as 0 and is flagged, as zero_division=0 does."""
    return (100.0 * numerator / denominator, False) if denominator else (0.0, True)


def one_vs_rest(truth: Sequence[str], predicted: Sequence[str]) -> dict[str, Any]:
    """Per-action one-vs-rest accuracy/precision/recall/F1 in %, their mean (the paper's Avg) and exact match.

    Exact match is reported beside Avg because the paper's 89.50 % Avg accuracy is not the share of
    scenarios the policy got right (that is 79 %): with 4 actions, Avg accuracy = 100 - (100 - exact) / 2.
    """
    if len(truth) != len(predicted):
        raise ValueError(f"{len(truth)} ground-truth actions but {len(predicted)} predicted ones")
    if not truth:
        raise ValueError("nothing to score: no scenarios")
    for action in (*truth, *predicted):
        if action not in ACTIONS:
            raise ValueError(f"{action!r} is not one of {', '.join(ACTIONS)}")
    n = len(truth)
    per_action: dict[str, dict[str, Any]] = {}
    for action in ACTIONS:
        tp = sum(t == action and p == action for t, p in zip(truth, predicted, strict=True))
        fp = sum(t != action and p == action for t, p in zip(truth, predicted, strict=True))
        fn = sum(t == action and p != action for t, p in zip(truth, predicted, strict=True))
        tn = n - tp - fp - fn
        precision, precision_undefined = _percent(tp, tp + fp)
        recall, recall_undefined = _percent(tp, tp + fn)
        f1, f1_undefined = _percent(2 * tp, 2 * tp + fp + fn)  # = 2PR/(P+R) whenever that is defined
        per_action[action] = {
            "accuracy": 100.0 * (tp + tn) / n, "precision": precision, "recall": recall, "f1": f1,
            "precision_undefined": precision_undefined, "recall_undefined": recall_undefined,
            "f1_undefined": f1_undefined, "tp": tp, "fp": fp, "fn": fn, "tn": tn,
        }
    avg = {metric: sum(per_action[a][metric] for a in ACTIONS) / len(ACTIONS) for metric in METRICS}
    exact = 100.0 * sum(t == p for t, p in zip(truth, predicted, strict=True)) / n
    return {"per_action": per_action, "avg": avg, "exact_match": exact, "n": n}


def confusion_matrix(truth: Sequence[str], predicted: Sequence[str]) -> list[list[int]]:
    """Counts with rows = ground truth and columns = policy, both in ACTIONS order."""
    matrix = [[0] * len(ACTIONS) for _ in ACTIONS]
    for t, p in zip(truth, predicted, strict=True):
        matrix[ACTIONS.index(t)][ACTIONS.index(p)] += 1
    return matrix


def fleiss_kappa_from_counts(counts: Sequence[Sequence[int]]) -> float:
    """Fleiss' kappa of a subjects x categories table of rating counts; every row must sum to the same n >= 2."""
    if not counts:
        raise ValueError("Fleiss' kappa needs at least one subject")
    n = sum(counts[0])
    if n < 2 or any(sum(row) != n for row in counts) or any(len(row) != len(counts[0]) for row in counts):
        raise ValueError("every subject needs the same number (>= 2) of ratings over the same categories")
    subjects = len(counts)
    p_bar = sum((sum(c * c for c in row) - n) / (n * (n - 1)) for row in counts) / subjects
    totals = [sum(row[j] for row in counts) for j in range(len(counts[0]))]
    if sum(total > 0 for total in totals) == 1:  # one category only: P_e = 1 and every P_i = 1
        return 1.0
    p_e = sum((total / (subjects * n)) ** 2 for total in totals)
    return (p_bar - p_e) / (1 - p_e)


def fleiss_kappa(votes: Votes, n_raters: int | None = None) -> float | None:
    """Fleiss' kappa over the scenarios with exactly ``n_raters`` votes (default: the most any scenario has).

    Pass the number of referees as ``n_raters`` so that only scenarios every referee answered count.
    None when there are fewer than 2 raters or no such scenario: kappa is then undefined.
    """
    if n_raters is None:
        n_raters = max((len(v) for v in votes.values()), default=0)
    rows = [[list(v).count(a) for a in ACTIONS] for v in votes.values() if len(v) == n_raters]
    if n_raters < 2 or not rows:
        return None
    return fleiss_kappa_from_counts(rows)


# --- the study ---
def score_study(folder: Path | str, answers_dir: Path | str | None = None) -> dict[str, Any]:
    """Everything Table 2 needs, for every policy of the manifest, as one JSON-ready dict."""
    folder = Path(folder)
    manifest = load_manifest(folder, frames=False)
    if answers_dir is not None and not Path(answers_dir).is_dir():  # named, so a typo, not "nobody yet"
        raise StudyError(f"{answers_dir}: no such answers folder")
    answers = load_answers(folder / "answers" if answers_dir is None else answers_dir, manifest)
    active = sorted(name for name, votes in answers.items() if votes)  # empty files are ignored, but counted
    ids = [scenario["id"] for scenario in manifest["scenarios"]]
    votes = {sid: [answers[name][sid] for name in active if sid in answers[name]] for sid in ids}
    truth, tied = ground_truth(votes)
    scored = [sid for sid in ids if sid in truth]
    if not scored:
        raise StudyError(f"{folder}: no scenario has an answer yet, so there is nothing to score")
    everyone = {sid: v for sid, v in votes.items() if len(v) == len(active)}
    kappa = fleiss_kappa(everyone, len(active)) if len(active) >= 2 else None
    by_id = {scenario["id"]: scenario for scenario in manifest["scenarios"]}
    policies: dict[str, Any] = {}
    for policy in manifest["policies"]:
        true = [truth[sid] for sid in scored]
        predicted = [by_id[sid]["policies"][policy] for sid in scored]
        policies[policy] = {**one_vs_rest(true, predicted), "confusion": confusion_matrix(true, predicted)}
    unanswered = [sid for sid in ids if sid not in truth]
    return {
        "format": SCORES_FORMAT,
        "study": manifest.get("name", folder.name),
        "actions": list(ACTIONS),
        "n_scenarios": len(ids),
        "scored": len(scored),
        "unanswered": unanswered,
        "n_unanswered": len(unanswered),
        "tied": tied,
        "n_tied": len(tied),
        "ground_truth": {sid: truth[sid] for sid in scored},
        "vote_counts": {sid: {a: votes[sid].count(a) for a in ACTIONS} for sid in scored},
        "referees": {"names": active, "count": len(active), "answers": {n: len(v) for n, v in answers.items()},
                     "empty": sorted(name for name, v in answers.items() if not v)},
        "fleiss_kappa": kappa,
        "fleiss_scenarios": len(everyone) if kappa is not None else 0,
        "policies": policies,
    }


# --- output ---
def safe_name(policy: str) -> str:
    """A file-name-safe form of a policy name (run folder names may hold anything)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", policy) or "_"


def _table_rows(scores: Mapping[str, Any]) -> list[list[Any]]:
    rows: list[list[Any]] = []
    for policy, result in scores["policies"].items():
        for action in ACTIONS:
            rows.append([policy, action, *(round(result["per_action"][action][m], 2) for m in METRICS)])
        rows.append([policy, "avg", *(round(result["avg"][m], 2) for m in METRICS)])
        rows.append([policy, "exact_match", round(result["exact_match"], 2), "", "", ""])
    return rows


def _plot_confusion(policy: str, result: Mapping[str, Any], handle: IO[bytes]) -> None:
    matrix = result["confusion"]
    fig, ax = plt.subplots(figsize=(4.8, 4.2))
    try:
        ax.imshow(matrix, cmap="Blues")
        peak = max(max(row) for row in matrix)
        for i, row in enumerate(matrix):
            for j, count in enumerate(row):
                ax.text(j, i, str(count), ha="center", va="center",
                        color="white" if peak and count > peak / 2 else "black")
        ax.set_xticks(range(len(ACTIONS)), ACTIONS)
        ax.set_yticks(range(len(ACTIONS)), ACTIONS)
        ax.set_xlabel("policy")
        ax.set_ylabel("referees' majority")
        ax.set_title(f"{policy}: exact match {result['exact_match']:.2f} %")
        fig.tight_layout()
        fig.savefig(handle, format="png", dpi=100)
    finally:
        plt.close(fig)


def write_results(scores: Mapping[str, Any], out_dir: Path | str) -> list[Path]:
    """Write table.csv, scores.json and one confusion-<policy>.png per policy; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pngs: dict[str, str] = {}
    for policy in scores["policies"]:
        stem, k = f"confusion-{safe_name(policy)}", 1
        while f"{stem}.png" in pngs.values():  # two names that sanitise alike must not overwrite each other
            k += 1
            stem = f"confusion-{safe_name(policy)}-{k}"
        pngs[policy] = f"{stem}.png"
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    writer.writerows(_table_rows(scores))
    write_atomic(out / "table.csv", lambda handle: handle.write(text.getvalue()))
    payload = {**scores, "confusion_png": pngs}
    write_atomic(out / "scores.json", lambda handle: handle.write(json.dumps(payload, indent=2) + "\n"))
    paths = [out / "table.csv", out / "scores.json"]
    for policy, name in pngs.items():
        result = scores["policies"][policy]
        write_atomic(out / name, lambda handle, p=policy, r=result: _plot_confusion(p, r, handle), binary=True)
        paths.append(out / name)
    return paths


def format_table(scores: Mapping[str, Any]) -> str:
    """The paper's Table 2 as plain text: one block per policy, then how the ground truth was formed."""
    lines = [f"Table 2, study {scores['study']}: {scores['scored']} of {scores['n_scenarios']} scenarios scored, "
             "one-vs-rest in %", ""]
    flagged = False
    for policy, result in scores["policies"].items():
        lines += [policy, f"  {'':<10} Acc / Prec / Rec / F1"]
        for action in ACTIONS:
            row = result["per_action"][action]
            cells = [f"{row['accuracy']:.2f}"]
            for metric in ("precision", "recall", "f1"):
                mark = "*" if row[f"{metric}_undefined"] else ""
                flagged = flagged or bool(mark)
                cells.append(f"{row[metric]:.2f}{mark}")
            lines.append(f"  {action.capitalize():<10} " + " / ".join(cells))
        lines.append(f"  {'Avg':<10} " + " / ".join(f"{result['avg'][m]:.2f}" for m in METRICS))
        lines += [f"  Exact-match agreement: {result['exact_match']:.2f} %", ""]
    if flagged:
        lines.append("* undefined (the action is never chosen, or never the ground truth), counted as 0")
    kappa = scores["fleiss_kappa"]
    lines += [
        f"Tied scenarios: {scores['n_tied']} (a tie goes to the first tied action in {', '.join(ACTIONS)} order)",
        f"Unanswered scenarios: {scores['n_unanswered']} (left out)",
        f"Referees: {scores['referees']['count']}",
        f"Fleiss' kappa: {kappa:.3f} over {scores['fleiss_scenarios']} scenarios answered by every referee"
        if kappa is not None else "Fleiss' kappa: n/a (fewer than 2 referees, or no scenario every referee answered)",
    ]
    return "\n".join(lines)
