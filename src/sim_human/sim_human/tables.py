"""SimDRLSR reaction tables, loaded from the CSV files shipped in ``sim_human/data``.

The tables are never retyped: each (emotion group, table mode) pair is one of the simulator's
``<Group>Emotion/<mode>_hri_probabilities.csv`` files, read by row position exactly as
``AvatarBehaviors.cs`` reads them (the row labels are ignored there too).
"""

from __future__ import annotations

import csv
import random
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

EMOTION_GROUPS = ("neutral", "positive", "negative")
TABLE_MODES = ("engaged", "human_notengd", "robot_notengd")
PERCEIVED_ACTIONS = ("wait", "look", "wave", "handshake")
DISTANCE_BANDS = ("close", "middle", "far")
DECISIONS = ("ignore", "wait", "look", "move", "handshake")

_FOLDERS = {"neutral": "NeutralEmotion", "positive": "PositiveEmotion", "negative": "NegativeEmotion"}
# The ad04963 version of the Neutral/engaged table differs only in HSClose (10/0/0/0/90).
ALTERNATE_NEUTRAL_HSCLOSE_FILE = "engaged_hri_probabilities.ad04963.csv"


def data_dir() -> Path:
    """Folder of the packaged data files (tables, parameters.json)."""
    return Path(str(resources.files("sim_human") / "data"))


def read_table_csv(path: Path) -> list[tuple[float, ...]]:
    """Read one 12-row table as file percentages in the order Ignore/Wait/Look/Move/Handshake."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle, delimiter=";"))
    header, body = rows[0], [row for row in rows[1:] if any(cell.strip() for cell in row)]
    if [cell.strip().lower() for cell in header[1:6]] != list(DECISIONS):
        raise ValueError(f"{path}: unexpected header {header!r}")
    if len(body) != 12:
        raise ValueError(f"{path}: expected 12 rows, found {len(body)}")
    return [tuple(float(cell) for cell in row[1:6]) for row in body]


def cumulative_thresholds(percent_row: tuple[float, ...]) -> tuple[float, ...]:
    """The sampler's cumulative thresholds: sums of the first four columns, Handshake forced to 1.0.

    This reproduces the simulator's quirks: rows that sum below 100 give Handshake the remainder,
    rows above 100 truncate their later columns.
    """
    thresholds, total = [], 0.0
    for value in percent_row[:4]:
        total += value / 100.0
        thresholds.append(total)
    thresholds.append(1.0)
    return tuple(thresholds)


def effective_probabilities(percent_row: tuple[float, ...]) -> tuple[float, ...]:
    """The probabilities the cumulative sampler actually produces for u ~ U[0, 1)."""
    probs, previous = [], 0.0
    for threshold in cumulative_thresholds(percent_row):
        clipped = min(max(threshold, 0.0), 1.0)
        probs.append(max(clipped - previous, 0.0))
        previous = max(previous, clipped)
    return tuple(probs)


def row_index(action: str, band: str) -> int:
    """Row position used by the simulator (enum ``InteractionType``)."""
    return PERCEIVED_ACTIONS.index(action) * 3 + DISTANCE_BANDS.index(band)


@dataclass(frozen=True)
class ReactionTables:
    """The nine tables as file percentages, indexed ``[group][mode][row]``."""

    percent: dict[str, dict[str, list[tuple[float, ...]]]]

    @classmethod
    def load(cls, alternate_neutral_hsclose: bool = False, folder: Path | None = None) -> ReactionTables:
        root = (folder or data_dir()) / "tables"
        percent: dict[str, dict[str, list[tuple[float, ...]]]] = {}
        for group in EMOTION_GROUPS:
            percent[group] = {}
            for mode in TABLE_MODES:
                name = f"{mode}_hri_probabilities.csv"
                if alternate_neutral_hsclose and group == "neutral" and mode == "engaged":
                    name = ALTERNATE_NEUTRAL_HSCLOSE_FILE
                percent[group][mode] = read_table_csv(root / _FOLDERS[group] / name)
        return cls(percent)

    def row(self, group: str, mode: str, action: str, band: str) -> tuple[float, ...]:
        return self.percent[group][mode][row_index(action, band)]

    def draw(self, group: str, mode: str, action: str, band: str, rng: random.Random) -> str:
        """One draw of the simulator's sampler: the first cumulative threshold >= u."""
        u = rng.random()
        thresholds = cumulative_thresholds(self.row(group, mode, action, band))
        for decision, threshold in zip(DECISIONS, thresholds, strict=True):
            if threshold >= u:
                return decision
        return DECISIONS[-1]
