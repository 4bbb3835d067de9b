"""bench/camera_mode.py: the paired vga - qvga summary of trained runs' greedy returns."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))
from camera_mode import summary, table  # noqa: E402


def test_the_difference_is_paired_per_run_and_each_mode_has_its_mean() -> None:
    rows = [{"run": run, "style": "heldout", "mode": mode, "greedy": value}
            for run, qvga, vga in (("a", 10.0, 8.0), ("b", 14.0, 13.0)) for mode, value in (("qvga", qvga),
                                                                                          ("vga", vga))]
    rows += [{"run": "a", "style": "own", "mode": "qvga", "greedy": 1.0},
             {"run": "a", "style": "own", "mode": "vga", "greedy": 4.0}]
    result = summary(rows, reps=200)
    held = result["heldout"]
    assert held["runs"] == 2
    assert held["qvga"]["mean"] == pytest.approx(12.0) and held["vga"]["mean"] == pytest.approx(10.5)
    assert held["vga_minus_qvga"]["mean"] == pytest.approx(-1.5)  # (-2 + -1) / 2, not a difference of unpaired draws
    assert -2.0 <= held["vga_minus_qvga"]["ci"][0] <= -1.5 <= held["vga_minus_qvga"]["ci"][1] <= -1.0
    assert result["own"]["vga_minus_qvga"]["mean"] == pytest.approx(3.0)
    lines = table(result).splitlines()
    assert lines[2].startswith("| heldout | 2 | +12.00 [") and "| -1.50 [" in lines[2]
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
