"""The README's three referee commands end to end: export from a bag, answers through the page's API,
score to Table 2 (the browser itself is driven in test_referee_page.py)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from socialdqn_agent.cli import main
from socialdqn_referee.server import create_app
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
    printed = capsys.readouterr().out.splitlines()
    # One scenario per action x emotion cell: 4 per action. Alice and Bob accept every shown action, Carol only
    # wait (voting wait elsewhere), so the majority is the shown action and the recorded policy is always right.
    assert printed[0] == "Table 2, study flow: 16 of 16 scenarios scored, one-vs-rest in %"
    block = printed.index("recorded")
    assert printed[block + 2: block + 8] == [
        "  Wait       100.00 / 100.00 / 100.00 / 100.00", "  Look       100.00 / 100.00 / 100.00 / 100.00",
        "  Wave       100.00 / 100.00 / 100.00 / 100.00", "  Handshake  100.00 / 100.00 / 100.00 / 100.00",
        "  Avg        100.00 / 100.00 / 100.00 / 100.00", "  Exact-match agreement: 100.00 %"]
    # Fleiss: 4 wait scenarios 3-0 (P = 1), 12 others 2-1 (P = (4 + 1 - 3) / 6 = 1/3): P-bar = (4 + 4) / 16 = 1/2;
    # votes wait 4*3 + 12 = 24, look, wave, handshake 8 each of 48: Pe = (24^2 + 3 * 8^2) / 48^2 = 1/3;
    # kappa = (1/2 - 1/3) / (1 - 1/3) = 1/4.
    assert "Fleiss' kappa: 0.250 over 16 scenarios answered by every referee" in printed
    assert "Tied scenarios: 0 (a tie goes to the first tied action in wait, look, wave, handshake order)" in printed
    rows = list(csv.DictReader((study / "results" / "table.csv").open()))
    recorded = {row["action"]: row for row in rows if row["policy"] == "recorded"}
    assert float(recorded["exact_match"]["accuracy"]) == 100.0  # alice and bob outvote carol everywhere
    assert {row["policy"] for row in rows} == set(manifest["policies"])
    scores = json.loads((study / "results" / "scores.json").read_text())
    assert scores["referees"]["count"] == 3 and scores["n_tied"] == 0
    assert all((study / "results" / name).is_file() for name in scores["confusion_png"].values())


def test_errors_reach_the_user_as_one_line(tmp_path: Path, capsys) -> None:
    assert main(["referee", "score", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("socialdqn referee: error: ") and "no manifest.json" in err and err.count("\n") == 1
    assert main(["referee", "export", "--bags", str(tmp_path / "missing"), "--out", str(tmp_path / "s"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("socialdqn referee: error: ") and "missing" in err and err.count("\n") == 1
    assert not (tmp_path / "s").exists()
