"""The preset files (``presets/*.yaml``) and ``--set`` overrides, read without the simulator.

The agent node on a robot reads a preset through this module alone; :mod:`socialdqn_agent.config`
validates a whole training config on top of it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A configuration that cannot be used, with the reason."""


PRESETS_DIR = Path(str(resources.files("socialdqn_agent") / "presets"))


def preset_names() -> list[str]:
    return sorted(path.stem for path in PRESETS_DIR.glob("*.yaml"))


def load_preset(name_or_path: str) -> dict[str, Any]:
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESETS_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise ConfigError(f"unknown preset {name_or_path!r}; choose one of {', '.join(preset_names())}")
    try:
        with open(path) as handle:
            data = yaml.safe_load(handle)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:  # a mistyped path, or not YAML
        raise ConfigError(f"{path}: cannot read the preset ({error})") from error
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a preset must be a mapping")
    return data


# what a run writes about itself (its code, data and sources): set by an override, it would misstate the run
RECORDED_KEYS = ("git_commit", "bags", "bag_sources", "learned_from", "init", "teacher")


def apply_override(config: dict[str, Any], assignment: str) -> None:
    """Apply ``a.b.c=value`` (the value parsed as YAML) in place."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key:
        raise ConfigError(f"override {assignment!r} must look like section.key=value")
    parts = key.strip().split(".")
    if parts[0] in RECORDED_KEYS:
        raise ConfigError(f"override {assignment!r}: {parts[0]} is recorded by the run itself, not set")
    node = config
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"override {assignment!r}: {part} is not a section")
    try:
        node[parts[-1]] = yaml.safe_load(raw)
    except yaml.YAMLError as error:  # e.g. --set learner.lr=[1
        raise ConfigError(f"override {assignment!r}: the value is not YAML ({error})") from error
