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
BASE_PRESET = "paper"  # where a config's missing hyper-parameters and world come from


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


FILLED_SECTIONS = ("learner", "replay", "updates", "exploration", "evaluation", "offline", "distill")
FILLED_KEYS = ("seed", "episodes", "social", "device", "checkpoint_every")


def with_preset_defaults(data: dict[str, Any], base: dict[str, Any] | None = None) -> dict[str, Any]:
    """``data`` with every hyper-parameter it leaves out taken from the paper preset: the presets are the only
    defaults. A custom YAML may name only what it changes, and a run folder from before a key existed (e.g.
    ``learner.augment``, ``learner.precision``) reads back with the paper's value, which is the behaviour
    before that key. The world (``env``, see :func:`load_new_config` and ``config.saved_env``) and the
    rewards (the paper's Table 1) have their own rules. ``base``: the paper preset, when already read."""
    base = base or load_preset(BASE_PRESET)
    filled = {**{key: base[key] for key in FILLED_KEYS}, **data}
    for section in FILLED_SECTIONS:
        given = data.get(section)
        if given is None or isinstance(given, dict):  # anything else is refused by _section
            filled[section] = {**base[section], **(given or {})}
    return filled


def load_new_config(name_or_path: str) -> dict[str, Any]:
    """A preset as a new run (or an untrained agent) starts from it, every value filled
    (:func:`with_preset_defaults`); an ``env`` that leaves values out takes
    them from the paper preset's (the calibrated world, 25 steps, 4 classes); only a run folder's config
    without them is one from before they existed (``config.saved_env``)."""
    data, base = load_preset(name_or_path), load_preset(BASE_PRESET)
    if data.get("env") is None or isinstance(data["env"], dict):  # anything else is refused by the checks
        data["env"] = {**base["env"], **(data.get("env") or {})}
    return with_preset_defaults(data, base)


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
