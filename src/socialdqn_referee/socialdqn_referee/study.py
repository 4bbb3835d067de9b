"""The study folder's formats (docs/referee-study.md) in one place: names, checks, atomic writes.

Export writes a manifest, the page reads it and writes answers, scoring reads both; all three
use these definitions, so a folder one of them accepts is a folder the others understand.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

from socialdqn_common.actions import ACTIONS
from socialdqn_common.state import FRAMES
from werkzeug.security import safe_join

from socialdqn_referee.errors import StudyError

STUDY_FORMAT = "socialdqn-referee-study/1"
ANSWERS_FORMAT = "socialdqn-referee-answers/1"
SCENARIO_ID = re.compile(r"s[0-9]{3,}")  # use with fullmatch
REFEREE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,31}")  # use with fullmatch; no path can be built from it
NAME_RULE = "a letter, then up to 31 letters, digits, '_' or '-'"
_UMASK = os.umask(0o022)  # reading the umask sets it: put back at once, at import, before any thread writes
os.umask(_UMASK)


def now_utc() -> str:
    """The study's timestamp format (manifest ``created``, answers ``time``), e.g. 2026-12-13T17:31:02Z."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise StudyError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise StudyError(f"{path}: not readable JSON ({error})") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path}: the top level must be a JSON object")
    return data


def write_atomic(path: Path, write: Callable[[IO[Any]], None], binary: bool = False) -> None:
    """Write through a temp file in the same folder and ``os.replace``: a reader or a crash never
    sees half a file. The file gets the mode a plain ``open`` would give (``mkstemp``'s is 0600), so a
    study folder shared by several accounts stays readable after a write."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="", encoding="utf-8") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_json_atomic(path: Path, data: Any) -> None:
    write_atomic(path, lambda handle: handle.write(json.dumps(data, indent=2) + "\n"))


def check_action(value: Any, path: Path, field: str) -> None:
    if value not in ACTIONS:
        raise StudyError(f"{path}: {field} is {value!r}, not one of {', '.join(ACTIONS)}")


def _check_scenario(root: Path, path: Path, scenario: Any, policies: list[str], where: str, frames: bool) -> str:
    if not isinstance(scenario, dict):
        raise StudyError(f"{path}: {where} must be an object")
    sid = scenario.get("id")
    if not isinstance(sid, str) or not SCENARIO_ID.fullmatch(sid):
        raise StudyError(f"{path}: {where}.id is {sid!r}, which does not match ^{SCENARIO_ID.pattern}$")
    if not isinstance(scenario.get("emotion"), str):
        raise StudyError(f"{path}: {where} ({sid}): emotion must be a string")
    check_action(scenario.get("action"), path, f"{where}.action")
    actions = scenario.get("policies")
    if not isinstance(actions, dict):
        raise StudyError(f"{path}: {where}.policies must be an object")
    for policy in policies:
        if policy not in actions:
            raise StudyError(f"{path}: {where}.policies has no action for policy {policy!r}")
        check_action(actions[policy], path, f"{where}.policies[{policy!r}]")
    paths = scenario.get("frames")
    if not isinstance(paths, list) or len(paths) != FRAMES or not all(isinstance(f, str) for f in paths):
        raise StudyError(f"{path}: {where} ({sid}): frames must be a list of {FRAMES} paths")
    for frame in paths if frames else ():
        resolved = safe_join(str(root), frame)
        if resolved is None:
            raise StudyError(f"{path}: {where} ({sid}): frame path {frame!r} leaves the study folder")
        if not Path(resolved).is_file():
            raise StudyError(f"{path}: {where} ({sid}): frame {frame} is missing")
    return sid


def load_manifest(folder: Path | str, frames: bool = True) -> dict[str, Any]:
    """The checked manifest of a study folder: nobody downstream meets a half-formed scenario.
    ``frames`` False skips checking the frame files (scoring needs only the manifest and answers)."""
    root = Path(folder).resolve()
    path = root / "manifest.json"
    if not path.is_file():
        raise StudyError(f"{root} is not a referee study: no manifest.json (make one with `socialdqn referee export`)")
    manifest = read_json(path)
    if manifest.get("format") != STUDY_FORMAT:
        raise StudyError(f"{path}: format is {manifest.get('format')!r}, expected {STUDY_FORMAT!r}")
    if not isinstance(manifest.get("name"), str) or not manifest["name"]:
        raise StudyError(f"{path}: name must be a non-empty string")
    if manifest.get("actions") != list(ACTIONS):
        raise StudyError(f"{path}: actions is {manifest.get('actions')!r}, expected {list(ACTIONS)!r} (their order "
                         "decides ties)")
    policies = manifest.get("policies")
    if (not isinstance(policies, list) or not policies or len(set(policies)) != len(policies)
            or not all(isinstance(p, str) and p for p in policies)):
        raise StudyError(f"{path}: policies must be a non-empty list of distinct names, not {policies!r}")
    scenarios = manifest.get("scenarios")
    if not isinstance(scenarios, list) or not scenarios:
        raise StudyError(f"{path}: scenarios must be a non-empty list")
    seen: set[str] = set()
    for index, scenario in enumerate(scenarios):
        sid = _check_scenario(root, path, scenario, policies, f"scenarios[{index}]", frames)
        if sid in seen:
            raise StudyError(f"{path}: scenarios[{index}].id {sid!r} appears twice")
        seen.add(sid)
    return manifest
