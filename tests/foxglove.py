"""Foxglove's reader stack (npm: @mcap/core, @foxglove/rosmsg2-serialization), run on a bag in node.

`make test` installs it into tools/foxglove-reader/node_modules from its package-lock.json.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

READER = Path(__file__).resolve().parents[1] / "tools" / "foxglove-reader"


def read_with_foxglove(mcap: Path) -> dict[str, dict[str, Any]]:
    """``{topic: {"type", "count", "last"}}``: every message decoded, the last one of each topic kept."""
    node = shutil.which("node")
    assert node, "node is needed (Debian: apt-get install nodejs npm)"
    assert (READER / "node_modules").is_dir(), "run `make test` (it installs tools/foxglove-reader)"
    result = subprocess.run([node, str(READER / "read.mjs"), str(mcap)], capture_output=True, text=True,
                            timeout=300, cwd=READER)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)
