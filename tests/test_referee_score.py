"""Scoring the referee study (paper Table 2) against numbers worked out by hand, not by the code under test."""

from __future__ import annotations

import csv
import json
import random
from pathlib import Path

import pytest
from socialdqn_common.actions import ACTIONS
from socialdqn_referee.score import (
    CSV_HEADER,
    StudyError,
    fleiss_kappa,
    fleiss_kappa_from_counts,
    format_table,
    ground_truth,
    load_answers,
    one_vs_rest,
    score_study,
    write_results,
)
from socialdqn_referee.study import load_manifest, write_json_atomic

ORACLE = "oracle/v2"  # always right; the slash must not reach a file name
# Per scenario: the recorded (shown) action, the oracle's action, and each referee's vote (None: no answer).
SCENARIOS = {
    "s001": ("wait", "wait", {"alice": "wait", "bob": "wait", "carol": "wait"}),
    "s002": ("look", "look", {"alice": "look", "bob": "look", "carol": "wave"}),
    "s003": ("wave", "look", {"alice": "wave", "bob": "look", "carol": "handshake"}),  # 1-1-1 tie -> look
    "s004": ("wave", "wave", {"alice": "wave", "bob": "wave", "carol": "handshake"}),
    "s005": ("handshake", "wave", {"alice": "wave", "bob": "wave"}),  # carol skipped it
    "s006": ("wait", "handshake", {}),  # nobody answered
}
# Ground truth: s001 wait, s002 look, s003 look (tied: wave/look/handshake 1 each, look is first in
# ACTIONS order; file order would pick wave), s004 wave, s005 wave; s006 left out. Handshake is never the truth.


def _answer(shown: str, vote: str) -> dict[str, object]:
    acceptable = vote == shown
    return {"acceptable": acceptable, "better": None if acceptable else vote, "vote": vote, "shown": shown,
            "time": "2026-12-13T17:31:02Z"}


def _write_study(folder: Path) -> Path:
    scenarios = [{"id": sid, "emotion": "neutral", "action": shown, "policies": {"recorded": shown, ORACLE: oracle},
                  "frames": [f"frames/{sid}/{k}.png" for k in range(8)]}
                 for sid, (shown, oracle, _) in SCENARIOS.items()]
    manifest = {"format": "socialdqn-referee-study/1", "name": "pilot", "seed": 0, "actions": list(ACTIONS),
                "policies": ["recorded", ORACLE], "scenarios": scenarios}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    answers_dir = folder / "answers"
    answers_dir.mkdir()
    for referee in ("alice", "bob", "carol", "dave"):  # dave opened the page and answered nothing
        answers = {sid: _answer(shown, votes[referee])
                   for sid, (shown, _, votes) in SCENARIOS.items() if referee in votes}
        data = {"format": "socialdqn-referee-answers/1", "study": "pilot", "referee": referee,
                "order": list(SCENARIOS), "answers": answers}
        (answers_dir / f"{referee}.json").write_text(json.dumps(data))
    return folder


@pytest.fixture()
def study(tmp_path: Path) -> Path:
    (tmp_path / "pilot").mkdir()
    return _write_study(tmp_path / "pilot")


def _metrics(row: dict[str, object]) -> tuple[object, ...]:
    return tuple(pytest.approx(row[m]) for m in ("accuracy", "precision", "recall", "f1"))


def test_tiny_study_by_hand(study: Path) -> None:
    scores = score_study(study)
    assert scores["n_scenarios"] == 6 and scores["scored"] == 5
    assert scores["unanswered"] == ["s006"] and scores["n_unanswered"] == 1
    assert scores["tied"] == ["s003"] and scores["n_tied"] == 1
    assert scores["ground_truth"] == {"s001": "wait", "s002": "look", "s003": "look", "s004": "wave", "s005": "wave"}
    assert scores["referees"]["names"] == ["alice", "bob", "carol"] and scores["referees"]["count"] == 3
    assert scores["referees"]["answers"] == {"alice": 5, "bob": 5, "carol": 4, "dave": 0}
    assert scores["referees"]["empty"] == ["dave"]

    # recorded: truth [wait, look, look, wave, wave], predicted [wait, look, wave, wave, handshake]
    #   wait      TP1 FP0 FN0 TN4: 100 / 100 / 100 / 100
    #   look      TP1 FP0 FN1 TN3:  80 / 100 /  50 / 2*1/(2+0+1) = 66.667
    #   wave      TP1 FP1 FN1 TN2:  60 /  50 /  50 / 50
    #   handshake TP0 FP1 FN0 TN4:  80 /   0 (0/1, defined) / 0 (0/0, undefined) / 0
    #   avg: (100+80+60+80)/4 = 80, (100+100+50+0)/4 = 62.5, (100+50+50+0)/4 = 50, (100+66.667+50+0)/4 = 54.1667
    #   exact match 3/5 = 60 (and 80 = 100 - 40/2)
    recorded = scores["policies"]["recorded"]
    rows = recorded["per_action"]
    assert _metrics(rows["wait"]) == (100, 100, 100, 100)
    assert _metrics(rows["look"]) == (80, 100, 50, 200 / 3)
    assert _metrics(rows["wave"]) == (60, 50, 50, 50)
    assert _metrics(rows["handshake"]) == (80, 0, 0, 0)
    assert not rows["handshake"]["precision_undefined"] and rows["handshake"]["recall_undefined"]
    assert _metrics(recorded["avg"]) == (80, 62.5, 50, 650 / 12)
    assert recorded["exact_match"] == pytest.approx(60)
    assert recorded["confusion"] == [[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 1, 1], [0, 0, 0, 0]]

    # oracle: always right. Handshake is never the truth and (on scored scenarios) never predicted:
    # accuracy 100 (all TN), precision and recall 0/0 -> 0 and flagged, F1 0. Avg 100 / 75 / 75 / 75.
    oracle = scores["policies"][ORACLE]
    assert oracle["exact_match"] == pytest.approx(100)
    for action in ("wait", "look", "wave"):
        assert _metrics(oracle["per_action"][action]) == (100, 100, 100, 100)
    hand = oracle["per_action"]["handshake"]
    assert _metrics(hand) == (100, 0, 0, 0) and hand["precision_undefined"] and hand["recall_undefined"]
    assert _metrics(oracle["avg"]) == (100, 75, 75, 75)

    # Fleiss over s001-s004 (answered by all of alice, bob, carol; n = 3), counts wait/look/wave/handshake:
    #   s001 3 0 0 0: P = (9-3)/6 = 1;  s002 0 2 1 0: (5-3)/6 = 1/3;  s003 0 1 1 1: (3-3)/6 = 0;  s004 0 0 2 1: 1/3
    #   P̄ = (5/3)/4 = 5/12; totals 3, 3, 4, 2 of 12: P̄e = (9+9+16+4)/144 = 19/72; kappa = (30-19)/(72-19) = 11/53
    assert scores["fleiss_kappa"] == pytest.approx(11 / 53) and scores["fleiss_scenarios"] == 4

    text = format_table(scores)
    assert "  Look       80.00 / 100.00 / 50.00 / 66.67" in text
    assert "  Avg        80.00 / 62.50 / 50.00 / 54.17" in text
    assert "  Handshake  80.00 / 0.00 / 0.00* / 0.00\n" in text  # recall 0/0; precision 0/1 is defined
    assert "  Handshake  100.00 / 0.00* / 0.00* / 0.00*" in text
    assert "Exact-match agreement: 60.00 %" in text and "Exact-match agreement: 100.00 %" in text
    assert "Tied scenarios: 1" in text and "Unanswered scenarios: 1" in text and "Referees: 3" in text
    assert "Fleiss' kappa: 0.208 over 4 scenarios" in text  # 11/53 = 0.2075...


def test_one_vs_rest_by_hand() -> None:
    truth = ["wait", "wait", "wait", "look", "look", "wave", "handshake", "handshake"]
    predicted = ["wait", "wait", "look", "look", "wait", "handshake", "handshake", "wave"]
    # wait TP2 FP1 FN1 TN4: 75 / 66.67 / 66.67 / 4/6;  look TP1 FP1 FN1 TN5: 75 / 50 / 50 / 50
    # wave TP0 FP1 FN1 TN6: 75 / 0 / 0 / 0 (all defined);  handshake TP1 FP1 FN1 TN5: 75 / 50 / 50 / 50
    result = one_vs_rest(truth, predicted)
    rows = result["per_action"]
    assert _metrics(rows["wait"]) == (75, 200 / 3, 200 / 3, 200 / 3)
    assert _metrics(rows["look"]) == (75, 50, 50, 50)
    assert _metrics(rows["wave"]) == (75, 0, 0, 0)
    assert not (rows["wave"]["precision_undefined"] or rows["wave"]["recall_undefined"])
    assert _metrics(rows["handshake"]) == (75, 50, 50, 50)
    assert (rows["wait"]["tp"], rows["wait"]["fp"], rows["wait"]["fn"], rows["wait"]["tn"]) == (2, 1, 1, 4)
    assert _metrics(result["avg"]) == (75, 500 / 12, 500 / 12, 500 / 12)  # (66.67+50+0+50)/4
    assert result["exact_match"] == pytest.approx(50)

    # wave and handshake absent from both: accuracy 100, precision/recall 0 and flagged.
    # wait TP1 FP1 FN0 TN1: 66.67 / 50 / 100 / 2/3;  look TP1 FP0 FN1 TN1: 66.67 / 100 / 50 / 2/3
    result = one_vs_rest(["wait", "look", "look"], ["wait", "wait", "look"])
    rows = result["per_action"]
    assert _metrics(rows["wait"]) == (200 / 3, 50, 100, 200 / 3)
    assert _metrics(rows["look"]) == (200 / 3, 100, 50, 200 / 3)
    for action in ("wave", "handshake"):
        assert _metrics(rows[action]) == (100, 0, 0, 0)
        assert rows[action]["precision_undefined"] and rows[action]["recall_undefined"]
    assert _metrics(result["avg"]) == (250 / 3, 37.5, 37.5, 100 / 3)
    assert result["exact_match"] == pytest.approx(200 / 3)


def test_one_vs_rest_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="predicted"):
        one_vs_rest(["wait"], ["wait", "look"])
    with pytest.raises(ValueError, match="dance"):
        one_vs_rest(["wait"], ["dance"])
    with pytest.raises(ValueError, match="no scenarios"):
        one_vs_rest([], [])


def test_average_accuracy_is_half_way_from_exact_match() -> None:
    """Each error is wrong for exactly two one-vs-rest classes, so Avg accuracy = 100 - (100 - exact) / 2."""
    rng = random.Random(7)
    for _ in range(20):
        truth = [rng.choice(ACTIONS) for _ in range(100)]
        predicted = [t if rng.random() < rng.random() else rng.choice(ACTIONS) for t in truth]
        result = one_vs_rest(truth, predicted)
        errors = sum(t != p for t, p in zip(truth, predicted, strict=True))
        assert result["exact_match"] == pytest.approx(100 - errors)
        assert result["avg"]["accuracy"] == pytest.approx(100 * (1 - errors / 200))
        assert result["avg"]["accuracy"] == pytest.approx(100 - (100 - result["exact_match"]) / 2)
    # The paper's SocialDQN column: 21 errors in 100 give exact match 79 % and Avg accuracy 89.50 %.
    truth = ["wave"] * 21 + ["wait"] * 79
    result = one_vs_rest(truth, ["look"] * 21 + ["wait"] * 79)
    assert (result["exact_match"], result["avg"]["accuracy"]) == (pytest.approx(79), pytest.approx(89.5))


def test_ground_truth_ties_and_empty() -> None:
    paper_s007 = ["wave"] * 6 + ["handshake"] * 6 + ["look"]
    reversed_s008 = ["handshake"] * 6 + ["look"] + ["wave"] * 6  # file order must not matter
    truth, tied = ground_truth({"s007": paper_s007, "s008": reversed_s008, "s009": ["look", "wait", "look"],
                                "s010": []})
    assert truth == {"s007": "wave", "s008": "wave", "s009": "look"}
    assert tied == ["s007", "s008"]


def test_fleiss_kappa_wikipedia_example() -> None:
    counts = [[0, 0, 0, 0, 14], [0, 2, 6, 4, 2], [0, 0, 3, 5, 6], [0, 3, 9, 2, 0], [2, 2, 8, 1, 1],
              [7, 7, 0, 0, 0], [3, 2, 6, 3, 0], [2, 5, 3, 2, 2], [6, 5, 2, 1, 0], [0, 2, 2, 3, 7]]
    # Σ n_ij² per row: 196 60 70 94 74 98 58 46 66 66 = 828; P̄ = (828 - 140)/(10*14*13) = 688/1820 = 172/455.
    # Column totals 20 28 39 21 32 of 140: P̄e = 4170/19600 = 417/1960. Over 25480: P̄ = 9632, P̄e = 5421,
    # so kappa = (9632 - 5421)/(25480 - 5421) = 4211/20059 = 0.20993 (Wikipedia: 0.210).
    assert fleiss_kappa_from_counts(counts) == pytest.approx(4211 / 20059, rel=1e-12)
    assert round(fleiss_kappa_from_counts(counts), 3) == 0.210


def test_fleiss_kappa_edges() -> None:
    assert fleiss_kappa({"s001": ["wait"] * 3, "s002": ["wave"] * 3, "s003": ["look"] * 3}) == pytest.approx(1.0)
    assert fleiss_kappa({"s001": ["wave"] * 4, "s002": ["wave"] * 4}) == 1.0  # P̄e = 1 and P̄ = 1
    # Only scenarios with n_raters votes count: s002 (2 votes) is left out, so this is perfect agreement.
    assert fleiss_kappa({"s001": ["wait"] * 3, "s002": ["wait", "look"], "s003": ["look"] * 3}, 3) == 1.0
    assert fleiss_kappa({"s001": ["wait"], "s002": ["look"]}) is None  # one rater
    assert fleiss_kappa({"s001": ["wait", "look"]}, 3) is None  # nobody rated by all 3
    assert fleiss_kappa({}) is None
    with pytest.raises(ValueError, match="same number"):
        fleiss_kappa_from_counts([[2, 0], [1, 2]])


def test_write_results(study: Path, tmp_path: Path) -> None:
    scores = score_study(study)
    out = tmp_path / "results"
    paths = write_results(scores, out)
    pngs = {"confusion-recorded.png", "confusion-oracle_v2.png"}
    assert {p.name for p in paths} == {"table.csv", "scores.json", *pngs}
    assert sorted(p.name for p in out.iterdir()) == sorted(["table.csv", "scores.json", *pngs])  # no temp files
    for name in pngs:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    with open(out / "table.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == CSV_HEADER == ("policy", "action", "accuracy", "precision", "recall", "f1")
    assert len(rows) == 1 + 2 * 6
    by_key = {(r[0], r[1]): r[2:] for r in rows[1:]}
    assert [r[1] for r in rows[1:7]] == [*ACTIONS, "avg", "exact_match"]
    assert [float(v) for v in by_key[("recorded", "look")]] == [80.0, 100.0, 50.0, 66.67]
    assert [float(v) for v in by_key[("recorded", "avg")]] == [80.0, 62.5, 50.0, 54.17]
    assert by_key[("recorded", "exact_match")] == ["60.0", "", "", ""]
    assert float(by_key[(ORACLE, "exact_match")][0]) == 100.0

    data = json.loads((out / "scores.json").read_text())
    assert data["tied"] == ["s003"] and data["unanswered"] == ["s006"]
    assert data["policies"]["recorded"]["confusion"] == [[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 1, 1], [0, 0, 0, 0]]
    assert data["confusion_png"] == {"recorded": "confusion-recorded.png", ORACLE: "confusion-oracle_v2.png"}
    assert data["fleiss_kappa"] == pytest.approx(11 / 53)


def _edit_json(path: Path, change: dict[str, object]) -> None:
    data = json.loads(path.read_text())
    data.update(change)
    path.write_text(json.dumps(data))


def test_bad_manifest_format(study: Path) -> None:
    _edit_json(study / "manifest.json", {"format": "socialdqn-referee-study/2"})
    with pytest.raises(StudyError, match=r"manifest\.json: format is 'socialdqn-referee-study/2'"):
        load_manifest(study, frames=False)


def test_bad_answers_format(study: Path) -> None:
    _edit_json(study / "answers" / "bob.json", {"format": "answers/0"})
    with pytest.raises(StudyError, match=r"bob\.json: format is 'answers/0'"):
        score_study(study)


def test_vote_that_is_not_an_action(study: Path) -> None:
    path = study / "answers" / "alice.json"
    data = json.loads(path.read_text())
    data["answers"]["s002"]["vote"] = "dance"
    path.write_text(json.dumps(data))
    with pytest.raises(StudyError, match=r"alice\.json: answers\['s002'\]\.vote is 'dance'"):
        load_answers(study / "answers", load_manifest(study, frames=False))


def test_unknown_scenario_id(study: Path) -> None:
    path = study / "answers" / "carol.json"
    data = json.loads(path.read_text())
    data["answers"]["s999"] = _answer("wait", "wait")
    path.write_text(json.dumps(data))
    with pytest.raises(StudyError, match=r"carol\.json: answers has scenario id 's999', which is not in the manifest"):
        score_study(study)


def test_policy_action_that_is_not_an_action(study: Path) -> None:
    manifest = json.loads((study / "manifest.json").read_text())
    manifest["scenarios"][1]["policies"][ORACLE] = "jump"
    (study / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(StudyError, match=r"scenarios\[1\]\.policies\['oracle/v2'\] is 'jump'"):
        load_manifest(study, frames=False)


def test_nothing_answered(study: Path, tmp_path: Path) -> None:
    (tmp_path / "no-answers-here").mkdir()
    with pytest.raises(StudyError, match="no scenario has an answer"):
        score_study(study, tmp_path / "no-answers-here")


def test_a_named_answers_folder_must_exist(study: Path, tmp_path: Path) -> None:
    with pytest.raises(StudyError, match=r"pilot/answer: no such answers folder"):
        score_study(study, study / "answer")  # a typo of answers/


def test_answers_that_judged_other_actions(study: Path) -> None:
    """Another export under the same name (same ids, other scenarios): its answers are not scored."""
    path = study / "answers" / "bob.json"
    data = json.loads(path.read_text())
    data["answers"]["s003"] = {"acceptable": True, "better": None, "vote": "look", "shown": "look",
                               "time": "2026-12-13T17:31:02Z"}  # this study shows wave there
    path.write_text(json.dumps(data))
    with pytest.raises(StudyError, match=r"bob\.json: answers\['s003'\] judged the action 'look', but this study "
                                         r"shows 'wave' there"):
        score_study(study)


def test_atomic_writes_give_a_plain_files_mode(tmp_path: Path) -> None:
    """mkstemp makes 0600 files: a manifest rewritten by add-policy, or answers, would become unreadable to
    the other accounts of a shared study folder."""
    plain = tmp_path / "plain.json"
    plain.write_text("{}")
    mode = plain.stat().st_mode & 0o777
    assert mode & 0o044, "this check needs a umask that lets others read new files"
    for name in ("new.json", "plain.json"):  # a new file, and one replaced
        write_json_atomic(tmp_path / name, {"a": 1})
        assert (tmp_path / name).stat().st_mode & 0o777 == mode, name
