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


# SimDRLSR's enum InteractionType: the row order of every table file, which the simulator reads by position.
INTERACTION_TYPE = ["WaitClose", "WaitMiddle", "WaitFar", "LookClose", "LookMiddle", "LookFar",
                    "WaveClose", "WaveMiddle", "WaveFar", "HSClose", "HSMiddle", "HSFar"]


def test_row_index_follows_the_simulator_enum() -> None:
    assert row_index("wait", "close") == 0 and row_index("look", "close") == 3
    assert row_index("wave", "far") == 8 and row_index("handshake", "middle") == 10
    for action, prefix in ROW_PREFIX.items():
        for band in ("close", "middle", "far"):
            assert INTERACTION_TYPE[row_index(action, band)] == prefix + band.capitalize()


def shipped_table_files() -> list[Path]:
    return sorted((data_dir() / "tables").rglob("*.csv"))


def test_every_shipped_table_lists_its_rows_in_enum_order() -> None:
    """The loader ignores the labels (as the simulator does), so a file with moved rows would be misread."""
    files = shipped_table_files()
    assert len(files) == 10  # the nine tables and the ad04963 Neutral/engaged version
    for path in files:
        with open(path, newline="") as handle:
            labels = [row[0] for row in csv.reader(handle, delimiter=";")][1:]
        assert labels == INTERACTION_TYPE, path


# The primary rows that do not sum to 100, copied from SimDRLSR's files, with the probabilities its
# cumulative sampler gives them (worked out by hand: the first four columns as cumulative thresholds,
# Handshake forced to the remainder).
ROWS_NOT_SUMMING_TO_100 = {
    ("neutral", "human_notengd", "look", "close"): ((40.0, 0.0, 30.0, 20.0, 0.0), (0.4, 0.0, 0.3, 0.2, 0.1)),
    ("positive", "human_notengd", "look", "close"): ((40.0, 0.0, 30.0, 20.0, 0.0), (0.4, 0.0, 0.3, 0.2, 0.1)),
    ("positive", "robot_notengd", "look", "close"): ((20.0, 20.0, 0.0, 0.0, 0.0), (0.2, 0.2, 0.0, 0.0, 0.6)),
    ("positive", "robot_notengd", "handshake", "close"): ((20.0, 80.0, 20.0, 0.0, 0.0), (0.2, 0.8, 0.0, 0.0, 0.0)),
    ("negative", "engaged", "look", "close"): ((40.0, 20.0, 30.0, 0.0, 0.0), (0.4, 0.2, 0.3, 0.0, 0.1)),
}
# A few ordinary rows, also copied from SimDRLSR's files.
ORDINARY_ROWS = {
    ("neutral", "engaged", "wave", "middle"): (15.0, 0.0, 5.0, 80.0, 0.0),
    ("neutral", "engaged", "handshake", "close"): (25.0, 0.0, 0.0, 0.0, 75.0),
    ("positive", "robot_notengd", "wait", "close"): (20.0, 80.0, 0.0, 0.0, 0.0),
    ("positive", "robot_notengd", "wave", "close"): (20.0, 40.0, 40.0, 0.0, 0.0),
}


@pytest.mark.parametrize("key", list(ROWS_NOT_SUMMING_TO_100), ids="-".join)
def test_rows_that_do_not_sum_to_100_and_their_sampled_probabilities(tables: ReactionTables, key) -> None:
    percent, probabilities = ROWS_NOT_SUMMING_TO_100[key]
    assert tables.row(*key) == percent
    assert effective_probabilities(percent) == pytest.approx(probabilities, abs=1e-12)


def test_only_those_primary_rows_do_not_sum_to_100(tables: ReactionTables) -> None:
    off = {(g, m, a, b) for g in EMOTION_GROUPS for m in TABLE_MODES for a in PERCEIVED_ACTIONS
           for b in DISTANCE_BANDS if sum(tables.row(g, m, a, b)) != 100.0}
    assert off == set(ROWS_NOT_SUMMING_TO_100)


@pytest.mark.parametrize("key", list(ORDINARY_ROWS), ids="-".join)
def test_ordinary_rows_are_the_simulators(tables: ReactionTables, key) -> None:
    assert tables.row(*key) == ORDINARY_ROWS[key]
    assert effective_probabilities(ORDINARY_ROWS[key]) == pytest.approx(
        tuple(v / 100 for v in ORDINARY_ROWS[key]), abs=1e-12)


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
