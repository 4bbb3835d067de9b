"""Writes that never leave a half-written file behind (a killed process keeps the old one)."""

from __future__ import annotations

import os
from pathlib import Path


def atomic_write_text(path: Path, text: str) -> None:
    """The text written beside ``path``, flushed to disk, then renamed over it: a kill or a power loss leaves
    the old file or the new one, never an empty or partial one."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
