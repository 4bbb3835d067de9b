"""The README's three referee commands end to end: export from a bag, answers through the page's API,
score to Table 2 (the browser itself is driven in test_referee_page.py)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from socialdqn_agent.cli import main
from socialdqn_agent.referee.server import create_app
from test_referee_export import mixed_bag


def test_bags_to_a_scored_table_in_three_commands(tmp_path: Path, checkpoint: Path, capsys) -> None:
    study = tmp_path / "studies" / "flow"
    assert main(["referee", "export", "--bags", str(mixed_bag(tmp_path / "bag")), "--n", "16", "--policies",
                 str(checkpoint), "--out", str(study), "--no-progress"]) == 0
    manifest = json.loads((study / "manifest.json").read_text())
    client = create_app(study).test_client()  # what `referee serve` runs
    for referee in ("alice", "bob", "carol"):
        assert client.post("/api/referees", json={"name": referee}).status_code == 200
        for scenario in manifest["scenarios"]:
            shown = scenario["action"]
            accept = referee != "carol" or shown == "wait"  # carol prefers waiting
            answer = {"referee": referee, "scenario": scenario["id"], "acceptable": accept,
                      "better": None if accept else "wait"}
            assert client.post("/api/answers", json=answer).status_code == 200
    capsys.readouterr()
    assert main(["referee", "score", str(study)]) == 0
    printed = capsys.readouterr().out
    assert "Handshake" in printed and "Avg" in printed and "Fleiss" in printed
    rows = list(csv.DictReader((study / "results" / "table.csv").open()))
    recorded = {row["action"]: row for row in rows if row["policy"] == "recorded"}
    assert float(recorded["exact_match"]["accuracy"]) == 100.0  # alice and bob outvote carol everywhere
    assert {row["policy"] for row in rows} == set(manifest["policies"])
    scores = json.loads((study / "results" / "scores.json").read_text())
    assert scores["referees"]["count"] == 3 and scores["n_tied"] == 0
    assert all((study / "results" / name).is_file() for name in scores["confusion_png"].values())


def test_errors_reach_the_user_as_one_line(tmp_path: Path, capsys) -> None:
    assert main(["referee", "score", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err
    assert main(["referee", "export", "--bags", str(tmp_path / "missing"), "--out", str(tmp_path / "s")]) == 2
