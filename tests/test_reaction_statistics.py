"""Empirical reaction frequencies match the effective probabilities of the long CSV (binomial bounds)."""

from __future__ import annotations

import csv
import math
import random
from collections import Counter
from functools import cache

import pytest
from sim_human.config import SimConfig
from sim_human.human import SimHuman
from sim_human.robot import SimRobot
from sim_human.tables import DECISIONS, ReactionTables, data_dir

Key = tuple[str, str, str, str]  # (group, mode, perceived action, band)
Z = 5.0  # standard errors allowed per cell
BAND_DISTANCE_M = {"close": 1.5, "middle": 4.0, "far": 8.0}


@cache
def effective_rows() -> dict[Key, tuple[float, ...]]:
    """The primary rows' ``eff_*`` columns of the packaged long CSV."""
    with open(data_dir() / "hri_probabilities_long.csv", newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if row["status"] == "primary"]
    return {
        (r["emotion_group"], r["table_mode"], r["robot_action"], r["distance_band"]):
            tuple(float(r[f"eff_{d}"]) for d in DECISIONS)
        for r in rows
    }


def assert_frequencies(counts: Counter[str], n: int, expected: tuple[float, ...], label: object) -> None:
    """Each cell within Z binomial standard errors; exactly zero where p = 0, exactly n where p = 1."""
    for decision, p in zip(DECISIONS, expected, strict=True):
        k = counts.get(decision, 0)
        if p == 0.0:
            assert k == 0, (label, decision, k)
        elif p == 1.0:
            assert k == n, (label, decision, k)
        else:
            bound = Z * math.sqrt(p * (1 - p) / n)
            assert abs(k / n - p) <= bound, (label, decision, k / n, p, bound)


def test_draw_matches_every_primary_row() -> None:
    tables, rng, n = ReactionTables.load(), random.Random(20240611), 3000
    rows = effective_rows()
    assert len(rows) == 108
    for key, expected in rows.items():
        counts = Counter(tables.draw(*key, rng) for _ in range(n))
        assert_frequencies(counts, n, expected, key)


def decision_path_counts(key: Key, n: int, seed: int) -> Counter[str]:
    """``n`` first decisions of a fresh human placed so that ``key`` selects the table row."""
    group, mode, action, band = key
    config = SimConfig()
    robot = SimRobot(config, random.Random(0))
    human = SimHuman(config, ReactionTables.load(), random.Random(seed))
    robot.start_action(action, 0.0)
    now = 1.0  # inside the offer window (0.5-3.0 s) for a handshake
    xy = (BAND_DISTANCE_M[band], 0.0)  # on the robot's axis, facing it
    counts: Counter[str] = Counter()
    for _ in range(n):
        human.reset(xy, math.pi, group)
        human.engaged = mode != "human_notengd"
        robot.focused = mode != "robot_notengd"
        assert (human.table_mode(robot), human.distance_band(robot), human.perceived_action(now, robot)) == (
            mode, band, action)
        human.tick(now, 0.1, robot)
        assert len(human.decisions) == 1
        counts[human.decisions[0]] += 1
    return counts


@pytest.mark.parametrize("index, key", list(enumerate(effective_rows())), ids=["-".join(k) for k in effective_rows()])
def test_decision_path_frequencies_match_every_primary_row(index: int, key: Key) -> None:
    """Every primary row, reached by placing a human so that the human's own rules select it."""
    n = 3000
    counts = decision_path_counts(key, n, seed=1000 + index)
    assert_frequencies(counts, n, effective_rows()[key], key)
