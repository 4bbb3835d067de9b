"""bench/transfer_summary.py: the headline table of docs/transfer.md, pooled from the aggregate files on record."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import transfer_summary  # noqa: E402
from transfer_summary import Row, record_floors, summarize  # noqa: E402


def _group(label: str, runs: list[str], returns: list[float], random: float | None) -> dict:
    return {"label": label, "runs": runs, "greedy_returns": returns, "random_mean": random, "emotion_only_mean": None}


def _write(folder: Path, own: list[dict], heldout: list[dict]) -> None:
    for style, groups in (("own", own), ("heldout", heldout)):
        (folder / style).mkdir(parents=True)
        (folder / style / "aggregate.json").write_text(json.dumps({"groups": groups}))


@pytest.fixture
def record(tmp_path: Path) -> Path:
    """Two folders on record: one with two groups, one whose group was evaluated without the random policy."""
    _write(tmp_path / "a", own=[_group("fast x=2", ["r3"], [0.0], -20.0),  # listed in another order than held-out
                                _group("fast x=1", ["r1", "r2"], [10.0, 14.0], -20.0)],
           heldout=[_group("fast x=1", ["r1", "r2"], [4.0, 12.0], -20.0),
                    _group("fast x=2", ["r3"], [-5.0], -20.0)])
    _write(tmp_path / "b", own=[_group("fast", ["r4"], [20.0], None)], heldout=[_group("fast", ["r4"], [-20.0], None)])
    return tmp_path


def test_a_pooled_row_pairs_each_run_with_its_own_style(record: Path) -> None:
    summary = summarize(Row("pooled", (("a", "x=1"), ("b", "fast"))), record, random=-20.0, reps=200)
    assert len(summary.runs) == 3
    assert summary.own[0] == pytest.approx((10 + 14 + 20) / 3)
    assert summary.heldout[0] == pytest.approx((4 + 12 - 20) / 3)
    # advantages over random: held-out 24, 32, 0 (mean 56/3); own 30, 34, 40 (mean 104/3)
    assert summary.kept["of_means"] == pytest.approx(56 / 104)
    low, high = summary.kept["of_means_ci"]
    assert low < 56 / 104 < high


def test_a_source_must_name_exactly_one_group(record: Path) -> None:
    with pytest.raises(SystemExit, match="2 groups of a match 'fast x'"):
        summarize(Row("ambiguous", (("a", "fast x"),)), record, random=-20.0, reps=200)
    with pytest.raises(SystemExit, match="0 groups of a match 'y=3'"):
        summarize(Row("missing", (("a", "y=3"),)), record, random=-20.0, reps=200)


def test_the_floors_on_record_must_agree(record: Path) -> None:
    with pytest.raises(SystemExit, match="not one floor"):  # no emotion-only floor on record yet
        record_floors(record)
    path = record / "a" / "own" / "aggregate.json"
    own = json.loads(path.read_text())
    own["groups"][0]["emotion_only_mean"] = 2.5
    path.write_text(json.dumps(own))
    assert record_floors(record) == (-20.0, 2.5, None)
    own["groups"][1]["label"] += " face_labels=recall"  # the recall labels' floor is a floor of its own
    own["groups"][1]["emotion_only_mean"] = -1.0
    path.write_text(json.dumps(own))
    assert record_floors(record) == (-20.0, 2.5, -1.0)
    own["groups"][1]["label"] = "fast x=1"
    path.write_text(json.dumps(own))
    with pytest.raises(SystemExit, match="not one floor"):
        record_floors(record)


def test_the_rows_on_record_give_the_figures_docs_transfer_md_quotes() -> None:
    floors = record_floors(transfer_summary.RECORD)
    assert (floors.random, floors.emotion_only, floors.emotion_only_recall) == pytest.approx((-19.96, 2.24, -0.88))
    summaries = {row.name: summarize(row, transfer_summary.RECORD, floors.random, reps=200)
                 for row in transfer_summary.ROWS}
    assert [len(s.runs) for s in summaries.values()] == [5, 5, 5, 5, 5, 9, 9, 26, 5, 4, 5, 5, 5]
    recall = next(s for name, s in summaries.items() if name.startswith("the same recipe, face labels by"))
    # seeds 71-75, the per-seed table of docs/transfer.md
    assert recall.own[0] == pytest.approx((6.90 - 14.38 + 15.54 + 9.94 + 3.50) / 5)
    assert recall.heldout[0] == pytest.approx((5.12 - 21.18 + 14.54 + 13.30 + 1.16) / 5)
    assert recall.kept["of_means"] == pytest.approx(0.929, abs=5e-4)  # "92.9 %"
    every_4, every_2 = (next(s for name, s in summaries.items() if name.startswith(f"distilled, one update every {k}"))
                        for k in (4, 2))
    assert every_4.kept["of_means"] == pytest.approx(0.845, abs=5e-4)  # "84.5 %" of the nine paired teachers
    assert every_2.kept["of_means"] == pytest.approx(0.938, abs=5e-4)  # "93.8 %" of the same nine
    ungated = next(s for name, s in summaries.items() if name.endswith("every ungated draw"))
    assert ungated.kept["of_means"] == pytest.approx(0.905, abs=5e-4)  # "90.5 %" over the 26 ungated draws
    kept_by_gate = next(s for name, s in summaries.items() if "pair gate kept" in name)
    assert kept_by_gate.heldout[0] == pytest.approx((8.72 + 15.46 + 11.58 + 12.98) / 4)  # students 60, 62, 64, 66
    assert kept_by_gate.kept["of_means"] == pytest.approx(0.896, abs=5e-4)  # "89.6 %"
    image_only = summaries["image only: distilled, every 2"]  # seeds 0-2, then 3 and 4 on 2026-12-18
    assert image_only.heldout[0] == pytest.approx((-4.88 - 0.52 - 7.98 + 5.30 - 3.32) / 5)
    assert image_only.heldout[0] < floors.emotion_only  # "under the emotion-only floor"
