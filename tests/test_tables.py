"""The packaged reaction tables equal the reference long CSV, and the sampler's quirks are reproduced."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.tables import (
    DECISIONS,
    DISTANCE_BANDS,
    EMOTION_GROUPS,
    PERCEIVED_ACTIONS,
    TABLE_MODES,
    ReactionTables,
    data_dir,
    effective_probabilities,
    read_table_csv,
    row_index,
)

PERCENT_COLUMNS = tuple(f"p_{d}" for d in DECISIONS)
EFF_COLUMNS = tuple(f"eff_{d}" for d in DECISIONS)
ROW_PREFIX = {"wait": "Wait", "look": "Look", "wave": "Wave", "handshake": "HS"}
FOLDERS = {"neutral": "NeutralEmotion", "positive": "PositiveEmotion", "negative": "NegativeEmotion"}


def long_rows(status: str) -> list[dict[str, str]]:
    """Rows of the packaged long CSV with the given ``status``."""
    with open(data_dir() / "hri_probabilities_long.csv", newline="") as handle:
        return [row for row in csv.DictReader(handle) if row["status"] == status]


def values(row: dict[str, str], columns: tuple[str, ...]) -> tuple[float, ...]:
    return tuple(float(row[c]) for c in columns)


@pytest.fixture(scope="module")
def tables() -> ReactionTables:
    return ReactionTables.load()


def test_long_csv_has_the_documented_row_counts() -> None:
    assert len(long_rows("primary")) == 108
    assert len(long_rows("alternate_version")) == 12


def test_primary_tables_equal_the_long_csv(tables: ReactionTables) -> None:
    seen = set()
    for row in long_rows("primary"):
        key = (row["emotion_group"], row["table_mode"], row["robot_action"], row["distance_band"])
        group, mode, action, band = key
        assert row["row_label"] == ROW_PREFIX[action] + band.capitalize()
        assert tables.row(group, mode, action, band) == values(row, PERCENT_COLUMNS), key
        seen.add(key)
    assert seen == {(g, m, a, b) for g in EMOTION_GROUPS for m in TABLE_MODES
                    for a in PERCEIVED_ACTIONS for b in DISTANCE_BANDS}


def test_row_index_follows_the_simulator_enum() -> None:
    labels = [ROW_PREFIX[a] + b.capitalize() for a in PERCEIVED_ACTIONS for b in DISTANCE_BANDS]
    assert labels[:4] == ["WaitClose", "WaitMiddle", "WaitFar", "LookClose"]
    for index, (action, band) in enumerate((a, b) for a in PERCEIVED_ACTIONS for b in DISTANCE_BANDS):
        assert row_index(action, band) == index


@pytest.mark.parametrize("status", ["primary", "alternate_version"])
def test_effective_probabilities_equal_the_eff_columns(status: str) -> None:
    for row in long_rows(status):
        eff = effective_probabilities(values(row, PERCENT_COLUMNS))
        assert eff == pytest.approx(values(row, EFF_COLUMNS), abs=1e-9), row["row_label"]
        assert sum(eff) == pytest.approx(1.0)


def test_alternate_neutral_hsclose_changes_only_that_row(tables: ReactionTables) -> None:
    alternate = SocialEnv(SimConfig(alternate_neutral_hsclose=True)).tables
    assert alternate.row("neutral", "engaged", "handshake", "close") == (10.0, 0.0, 0.0, 0.0, 90.0)
    assert tables.row("neutral", "engaged", "handshake", "close") == (25.0, 0.0, 0.0, 0.0, 75.0)
    changed = [(g, m, i) for g in EMOTION_GROUPS for m in TABLE_MODES for i in range(12)
               if alternate.percent[g][m][i] != tables.percent[g][m][i]]
    assert changed == [("neutral", "engaged", row_index("handshake", "close"))]


def test_alternate_load_matches_the_alternate_csv_rows() -> None:
    alternate = ReactionTables.load(alternate_neutral_hsclose=True)
    for row in long_rows("alternate_version"):
        assert alternate.row("neutral", "engaged", row["robot_action"], row["distance_band"]) == values(
            row, PERCENT_COLUMNS)


def test_row_under_100_gives_handshake_the_remainder(tables: ReactionTables) -> None:
    row = tables.row("neutral", "human_notengd", "look", "close")
    assert row == (40.0, 0.0, 30.0, 20.0, 0.0)
    assert effective_probabilities(row) == pytest.approx((0.4, 0.0, 0.3, 0.2, 0.1))
    assert effective_probabilities((20.0, 20.0, 0.0, 0.0, 0.0)) == pytest.approx((0.2, 0.2, 0.0, 0.0, 0.6))


def test_row_over_100_truncates_later_columns(tables: ReactionTables) -> None:
    row = tables.row("positive", "robot_notengd", "handshake", "close")
    assert row == (20.0, 80.0, 20.0, 0.0, 0.0)
    assert effective_probabilities(row) == pytest.approx((0.2, 0.8, 0.0, 0.0, 0.0))


def test_handshake_file_value_is_ignored_by_the_sampler() -> None:
    # Only the first four columns count: Handshake is always the remainder.
    assert effective_probabilities((50.0, 0.0, 0.0, 0.0, 10.0)) == pytest.approx((0.5, 0.0, 0.0, 0.0, 0.5))


def write_table(path: Path, header: str, rows: list[str]) -> None:
    path.write_text("\n".join([header, *rows]) + "\n")


GOOD_HEADER = ";Ignore;Wait;Look;Move;Handshake"
GOOD_ROWS = [f"R{i};20;20;20;20;20" for i in range(12)]


def test_read_table_csv_accepts_a_well_formed_file(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    write_table(path, GOOD_HEADER, GOOD_ROWS)
    assert read_table_csv(path) == [(20.0,) * 5] * 12


@pytest.mark.parametrize(
    "header, rows",
    [
        (";Ignore;Wait;Look;Handshake;Move", GOOD_ROWS),
        ("Ignore;Wait;Look;Move;Handshake", GOOD_ROWS),
        (GOOD_HEADER, GOOD_ROWS[:11]),
        (GOOD_HEADER, [*GOOD_ROWS, "R12;20;20;20;20;20"]),
    ],
    ids=["columns-swapped", "header-shifted", "11-rows", "13-rows"],
)
def test_malformed_csv_raises_value_error(tmp_path: Path, header: str, rows: list[str]) -> None:
    path = tmp_path / "bad.csv"
    write_table(path, header, rows)
    with pytest.raises(ValueError):
        read_table_csv(path)


def test_load_rejects_a_malformed_table_in_the_folder(tmp_path: Path) -> None:
    shutil.copytree(data_dir() / "tables", tmp_path / "tables")
    assert ReactionTables.load(folder=tmp_path).percent == ReactionTables.load().percent
    target = tmp_path / "tables" / FOLDERS["negative"] / "robot_notengd_hri_probabilities.csv"
    write_table(target, GOOD_HEADER, GOOD_ROWS[:10])
    with pytest.raises(ValueError):
        ReactionTables.load(folder=tmp_path)
