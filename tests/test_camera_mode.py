"""bench/camera_mode.py: the paired vga - qvga summary of trained runs' greedy returns."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))
from camera_mode import by_training, summary, table, training_table  # noqa: E402


def test_the_difference_is_paired_per_run_and_each_mode_has_its_mean() -> None:
    """Rows come in any order (here the vga ones reversed): each run's two modes are paired by its name."""
    cells = (("b", 10.0, 8.0), ("a", 14.0, 13.0), ("c", 12.0, 12.0))  # vga - qvga: -2, -1, 0
    rows = [{"run": run, "style": "heldout", "mode": "qvga", "greedy": qvga} for run, qvga, _ in cells]
    rows += [{"run": run, "style": "heldout", "mode": "vga", "greedy": vga} for run, _, vga in reversed(cells)]
    rows += [{"run": "a", "style": "own", "mode": "qvga", "greedy": 1.0},
             {"run": "a", "style": "own", "mode": "vga", "greedy": 4.0}]
    result = summary(rows, reps=200)
    held = result["heldout"]
    assert held["runs"] == 3
    assert held["qvga"]["mean"] == pytest.approx(12.0) and held["vga"]["mean"] == pytest.approx(11.0)
    # paired, every resample's mean difference lies between the runs' own -2 and 0; unpaired (vga of one
    # run against qvga of another) the differences would reach -6 and +3
    low, high = held["vga_minus_qvga"]["ci"]
    assert held["vga_minus_qvga"]["mean"] == pytest.approx(-1.0) and -2.0 <= low < -1.0 < high <= 0.0
    assert result["own"]["vga_minus_qvga"]["mean"] == pytest.approx(3.0)
    lines = table(result).splitlines()
    assert lines[2].startswith("| heldout | 3 | +12.00 [") and "| -1.00 [" in lines[2]
    assert lines[3].startswith("| own | 1 | +1.00 [+1.00, +1.00] | +4.00 [+4.00, +4.00] | +3.00 [+3.00, +3.00] |")


def test_the_saved_evaluations_are_summarized_and_drawn_again(tmp_path: Path) -> None:
    saved = tmp_path / "results.json"
    pairs = (("a", (1.0, 2.0)), ("b", (3.0, 5.0)))  # vga - qvga: +1 and +2
    rows = [{"run": run, "style": "own", "mode": mode, "greedy": value}
            for run, values in pairs for mode, value in zip(("qvga", "vga"), values, strict=True)]
    saved.write_text(json.dumps({"rows": rows}))
    result = subprocess.run([sys.executable, str(BENCH / "camera_mode.py"), "--from", str(saved), "--plot",
                             str(tmp_path / "paired.png")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "| own | 2 | +2.00 [" in result.stdout and "| +1.50 [" in result.stdout
    assert (tmp_path / "paired.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_students_of_one_teacher_trained_in_the_two_modes_are_paired_and_grouped_apart() -> None:
    """Teachers t1, t2 each with a student trained at qvga and one at vga; t3's vga student has no
    partner and a run without a recorded teacher pairs with nothing."""
    returns = {("t1", "qvga"): (10.0, 8.0), ("t1", "vga"): (11.0, 11.0),  # (at qvga, at vga)
               ("t2", "qvga"): (6.0, 4.0), ("t2", "vga"): (5.0, 6.0), ("t3", "vga"): (0.0, 0.0)}
    rows = [{"run": f"{teacher}-{trained}", "style": "heldout", "mode": mode, "greedy": values[index],
             "trained": trained, "teacher": teacher}
            for (teacher, trained), values in returns.items() for index, mode in enumerate(("qvga", "vga"))]
    rows += [{"run": "old", "style": "heldout", "mode": mode, "greedy": 100.0} for mode in ("qvga", "vga")]
    result = by_training(rows, reps=200)["heldout"]
    # at vga: vga-trained 11 and 6 against qvga-trained 8 and 4, differences +3 and +2
    at_vga = result["vga"]
    assert at_vga["pairs"] == 2 and at_vga["vga_minus_qvga_trained"]["mean"] == pytest.approx(2.5)
    assert at_vga["qvga_trained"]["mean"] == pytest.approx(6.0) and at_vga["vga_trained"]["mean"] == pytest.approx(8.5)
    low, high = at_vga["vga_minus_qvga_trained"]["ci"]
    assert 2.0 <= low <= 2.5 <= high <= 3.0  # paired: between the two teachers' own differences
    assert result["qvga"]["vga_minus_qvga_trained"]["mean"] == pytest.approx(0.0)  # +1 and -1
    assert training_table({"heldout": result}).splitlines()[3].startswith("| heldout | vga | 2 | +6.00 [")
    # the per-run summary keeps the two training modes apart (and the old run, trained at qvga, with qvga's)
    groups = summary(rows, reps=200)
    assert groups["heldout"]["runs"] == 3 and groups["heldout (trained at vga)"]["runs"] == 3
