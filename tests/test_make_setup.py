"""`make test` does its own set-up: the referee page's browser is installed when missing, or the user
is told at once which command to run."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import pytest
from graph import ROOT

SCRIPT = ROOT / "tools" / "ensure-browser.sh"


def test_make_test_runs_the_browser_set_up_before_pytest() -> None:
    plan = subprocess.run(["make", "-n", "test"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert "tools/ensure-browser.sh" in plan and "-m pytest" in plan
    assert plan.index("tools/ensure-browser.sh") < plan.index("-m pytest")


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("runuser") is None, reason="needs root to become nobody")
def test_without_root_or_sudo_it_stops_at_once_with_the_command_to_run(tmp_path) -> None:
    env = {"PATH": "/usr/bin:/bin", "CHROMIUM": str(tmp_path / "no-chromium"), "CHROMEDRIVER": "/usr/bin/env"}
    started = time.monotonic()
    # the script on stdin: nobody may not be able to read a checkout under a root-only folder (mktemp -d)
    result = subprocess.run([shutil.which("runuser"), "-u", "nobody", "--", "bash", "-s"], env=env,
                            input=SCRIPT.read_text(), capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert "run: sudo apt-get update && sudo apt-get install -y chromium chromium-driver" in result.stderr
    assert "make test: installing" not in result.stderr and time.monotonic() - started < 10


def test_with_the_browser_present_it_does_nothing(tmp_path) -> None:
    present = tmp_path / "chromium"
    present.write_text("#!/bin/sh\n")
    present.chmod(0o755)
    env = {"PATH": str(tmp_path), "CHROMIUM": str(present), "CHROMEDRIVER": str(present)}  # no apt-get on PATH
    result = subprocess.run(["/bin/bash", str(SCRIPT)], env=env, capture_output=True, text=True, timeout=30)
    assert (result.returncode, result.stderr) == (0, "")
