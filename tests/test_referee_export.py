"""``socialdqn referee export``: stratified scenarios from bags written as the recorder writes them."""

from __future__ import annotations

import json
import random
from collections import Counter
from pathlib import Path

import cv2
import pytest
from bagfactory import CLASSES, S, step_record, write_bag
from socialdqn_common.actions import ACTIONS
from socialdqn_common.records import StateRecord
from socialdqn_referee.cli import add_parser  # noqa: F401 - the CLI wiring imports cleanly
from socialdqn_referee.export import ExportError, export_study, stratified

EXPRESSIONS = {"neutral": ("neutral", "neutral"), "positive": ("happy", "happiness"),
               "negative": ("sad", "sadness"), "no_face": ("", "no_face")}


def mixed_bag(path: Path, per_cell: int = 2, json_records: bool = False) -> Path:
    """Episodes covering every action x emotion cell, ``per_cell`` steps each, consistent throughout."""
    records, expressions, first = [], {}, 0
    for emotion in CLASSES:
        expression, label = EXPRESSIONS[emotion]
        for action in ACTIONS:
            for _ in range(per_cell):
                stamps = [(first + k) * S for k in range(8)]
                following = [(first + 12 + k) * S for k in range(8)]
                for stamp in stamps + following:
                    expressions[stamp] = expression
                index = CLASSES.index(emotion)
                episode = len(records) + 1  # one step per episode: states need not chain
                reward = {"handshake": -0.2, "wave": -0.1}.get(action, 0.0)  # failed: no touch, no gaze
                records.append(step_record(
                    episode, 1, first, action=action, action_id=f"a-{episode}", action_reward=reward, reward=reward,
                    state=StateRecord(stamps, [label] * 8, index),
                    next_state=StateRecord(following, [label] * 8, index)))
                first += 24
    return write_bag(path, records, expressions=expressions, json_records=json_records)


def test_export_is_stratified_self_contained_and_seeded(tmp_path: Path, checkpoint: Path) -> None:
    bag = mixed_bag(tmp_path / "bag")
    manifest = export_study([bag], tmp_path / "studies" / "pilot", n=16, seed=3, runs=[checkpoint], progress=False)
    study = tmp_path / "studies" / "pilot"
    scenarios = manifest["scenarios"]
    assert len(scenarios) == 16 and [s["id"] for s in scenarios] == [f"s{k:03d}" for k in range(1, 17)]
    cells = Counter((s["action"], s["emotion"]) for s in scenarios)
    assert len(cells) == 16, "16 cells, one scenario from each"
    assert json.loads((study / "manifest.json").read_text()) == manifest
    assert manifest["format"] == "socialdqn-referee-study/1" and manifest["actions"] == list(ACTIONS)
    run_name = checkpoint.resolve().name
    assert manifest["policies"] == ["recorded", "random", run_name]
    for scenario in scenarios:
        assert scenario["policies"]["recorded"] == scenario["action"]
        assert set(scenario["policies"].values()) <= set(ACTIONS)
        assert len(scenario["frames"]) == 8 and len(scenario["stamps_ns"]) == 8
        frame = cv2.imread(str(study / scenario["frames"][0]), cv2.IMREAD_UNCHANGED)
        assert frame.shape == (240, 320) and frame[0, 0] == scenario["stamps_ns"][0] // S % 250  # as recorded
    assert (study / "answers").is_dir()
    again = export_study([bag], tmp_path / "studies" / "again", n=16, seed=3, runs=[checkpoint], progress=False)
    assert [s["stamps_ns"] for s in again["scenarios"]] == [s["stamps_ns"] for s in scenarios]
    assert [s["policies"] for s in again["scenarios"]] == [s["policies"] for s in scenarios]


@pytest.mark.parametrize("json_records", [False, True], ids=["typed", "json-records"])
def test_fewer_transitions_than_asked_exports_them_all(tmp_path: Path, json_records: bool) -> None:
    """Also from a bag of a recorder before the typed topics (its records JSON in std_msgs/String)."""
    bag = mixed_bag(tmp_path / "bag", per_cell=1, json_records=json_records)
    manifest = export_study([bag], tmp_path / "s", n=100, progress=False)
    assert len(manifest["scenarios"]) == 16
    assert Counter(s["emotion"] for s in manifest["scenarios"]) == dict.fromkeys(CLASSES, 4)


def test_stratified_takes_round_robin_from_every_cell() -> None:
    class Fake:
        def __init__(self, action: int, emotion: int) -> None:
            self.action, self.state_emotion = action, emotion
    steps = [Fake(0, 1)] * 50 + [Fake(3, 2)] * 2 + [Fake(2, 0)]
    picked = stratified(steps, 6, random.Random(0))
    assert Counter((s.action, s.state_emotion) for s in picked) == {(0, 1): 3, (3, 2): 2, (2, 0): 1}


def test_an_existing_study_is_never_overwritten_and_bad_bags_are_refused(tmp_path: Path) -> None:
    bag = mixed_bag(tmp_path / "bag", per_cell=1)
    (tmp_path / "taken").mkdir()
    with pytest.raises(ExportError, match="exists"):
        export_study([bag], tmp_path / "taken", n=4, progress=False)
    empty = write_bag(tmp_path / "empty", [])
    with pytest.raises(ExportError, match="no usable transitions"):
        export_study([empty], tmp_path / "new", n=4, progress=False)
    assert not (tmp_path / "new").exists() and not list(tmp_path.glob(".new-*"))
