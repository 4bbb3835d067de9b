"""Training configuration: one YAML file per preset (``presets/*.yaml``), overridable from the CLI.

The YAML is the single source of truth for a preset; this module only loads, overrides and
validates it into typed sections so a typo or a bad value fails before any training starts.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass
from typing import Any

import yaml
from sim_human.config import PRE_CALIBRATION_WORLD, SimConfig
from sim_human.styles import TRAINING_STYLES
from socialdqn_common.reward import RewardTable
from socialdqn_common.settings import dataclass_from_dict

from socialdqn_agent.learner import LearnerConfig, default_device
from socialdqn_agent.presets import (
    BASE_PRESET,
    FILLED_KEYS,
    RECORDED_KEYS,
    ConfigError,
    apply_override,
    load_new_config,
    load_preset,
    with_preset_defaults,
)

_TOP_KEYS = {"preset", "seed", "episodes", "social", "device", "env", "rewards", "learner", "replay", "updates",
             "exploration", "checkpoint_every", "evaluation", "offline", "distill", *RECORDED_KEYS}


@dataclass
class ReplaySection:
    capacity: int
    min_size: int
    storage: str


@dataclass
class UpdatesSection:
    every: str  # episode | step
    interval: int
    count: int


@dataclass
class _TopLevel:
    """The top-level keys, typed as the sections are (``--set social=nope`` must not read as true)."""

    seed: int
    episodes: int
    social: bool
    device: str
    checkpoint_every: int


@dataclass
class ExplorationSection:
    kind: str  # exponential_per_episode | linear_per_step
    start: float
    end: float
    decay: float

    def epsilon(self, episode: int, global_step: int) -> float:
        if self.kind == "exponential_per_episode":
            return max(self.end, self.start * self.decay**episode)
        fraction = min(1.0, global_step / self.decay)
        return self.start + fraction * (self.end - self.start)


@dataclass
class OfflineSection:
    """``socialdqn train-offline``: gradient updates on a fixed dataset of recorded transitions."""

    updates: int
    log_every: int
    checkpoint_every: int


@dataclass
class DistillSection:
    """``socialdqn distill``: a student learns a trained teacher's Q-values from another camera style."""

    steps: int  # environment steps the student acts for, each labelled by the teacher
    update_every: int  # steps per gradient update
    lr: float
    epsilon: float  # the student's exploration while it collects states
    capacity: int  # labelled states kept (uint8 frames in RAM: about 0.3 MB each)
    min_size: int  # labelled states before the first update
    log_every: int  # steps per row of distill_log.csv
    ema: float | None  # decay per update of the saved student's weight average; None saves the last weights

    def __post_init__(self) -> None:
        if min(self.steps, self.update_every, self.capacity, self.min_size, self.log_every) < 1:
            raise ValueError("distill: steps, update_every, capacity, min_size and log_every must be >= 1")
        if self.ema is not None and not 0 < self.ema < 1:
            raise ValueError(f"distill: ema must be null or a decay in (0, 1), not {self.ema}")
        if not (self.lr > 0 and 0 <= self.epsilon <= 1):
            raise ValueError(f"distill: need lr > 0 and epsilon in [0, 1], not {self.lr} and {self.epsilon}")
        if self.min_size > self.capacity:
            raise ValueError(f"distill: min_size {self.min_size} exceeds capacity {self.capacity}")


@dataclass
class EvaluationSection:
    runs: int
    steps: int


def _section(cls, values: Any, name: str):
    if values is not None and not isinstance(values, dict):
        raise ConfigError(f"section {name!r} must be a mapping")
    try:
        return dataclass_from_dict(cls, values, name)
    except (TypeError, ValueError) as error:
        raise ConfigError(str(error)) from error


def saved_env(env: dict[str, Any] | None) -> dict[str, Any]:
    """A config's ``env`` section as the world it was trained in: one that names neither ``room_scale``
    nor ``idle_action_rule`` was written before 2026-12-16, in the old world (the presets name both)."""
    env = dict(env or {})
    if not set(PRE_CALIBRATION_WORLD) & set(env):
        env.update(PRE_CALIBRATION_WORLD)
    return env


@dataclass
class TrainConfig:
    raw: dict[str, Any]
    preset: str
    seed: int
    episodes: int
    social: bool
    device: str
    env: SimConfig
    rewards: RewardTable
    learner: LearnerConfig
    replay: ReplaySection
    updates: UpdatesSection
    exploration: ExplorationSection
    checkpoint_every: int
    evaluation: EvaluationSection
    offline: OfflineSection
    distill: DistillSection

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        data = copy.deepcopy(data)
        unknown = sorted(set(data) - _TOP_KEYS)
        if unknown:
            raise ConfigError(f"unknown top-level key(s): {', '.join(unknown)}")
        data = with_preset_defaults(data)  # and so written into the run's config.yaml: the run records every value
        top = _section(_TopLevel, {key: data[key] for key in FILLED_KEYS}, "config")
        data.update(asdict(top))  # the run records the values it ran with, as typed
        try:
            env = SimConfig.from_dict(saved_env(data.get("env")))
            rewards = RewardTable.from_dict(data.get("rewards"))
        except (TypeError, ValueError) as error:
            raise ConfigError(str(error)) from error
        config = cls(
            raw=data,
            preset=str(data.get("preset", "custom")),
            seed=top.seed,
            episodes=top.episodes,
            social=top.social,
            device=top.device,
            env=env,
            rewards=rewards,
            learner=_section(LearnerConfig, data.get("learner"), "learner"),
            replay=_section(ReplaySection, data.get("replay"), "replay"),
            updates=_section(UpdatesSection, data.get("updates"), "updates"),
            exploration=_section(ExplorationSection, data.get("exploration"), "exploration"),
            checkpoint_every=top.checkpoint_every,
            evaluation=_section(EvaluationSection, data.get("evaluation"), "evaluation"),
            offline=_section(OfflineSection, data.get("offline"), "offline"),
            distill=_section(DistillSection, data.get("distill"), "distill"),
        )
        config.validate()
        return config

    def validate(self) -> None:
        if self.episodes < 1:
            raise ConfigError("episodes must be >= 1")
        if self.env.camera_style not in TRAINING_STYLES:  # the held-out style measures transfer: never trained on
            raise ConfigError(f"env.camera_style {self.env.camera_style!r} is for evaluation only "
                              f"(socialdqn evaluate RUN --style {self.env.camera_style}); train with one of "
                              f"{TRAINING_STYLES}")
        if self.updates.every not in ("episode", "step") or self.updates.interval < 1 or self.updates.count < 0:
            raise ConfigError("updates: every must be episode|step, interval >= 1, count >= 0")
        if self.exploration.kind not in ("exponential_per_episode", "linear_per_step"):
            raise ConfigError("exploration.kind must be exponential_per_episode or linear_per_step")
        if not 0 <= self.exploration.end <= self.exploration.start <= 1:
            raise ConfigError("exploration: need 0 <= end <= start <= 1")
        exponential = self.exploration.kind == "exponential_per_episode"
        if not (0 < self.exploration.decay <= 1 if exponential else self.exploration.decay > 0):
            raise ConfigError("exploration.decay must be in (0, 1] per episode (exponential_per_episode) or > 0 "
                              "steps (linear_per_step)")
        if self.checkpoint_every < 1 or self.env.max_steps < 1:
            raise ConfigError("checkpoint_every and env.max_steps must be >= 1")
        if self.replay.storage not in ("lz4", "ram", "memmap"):
            raise ConfigError("replay.storage must be lz4, ram or memmap")
        if self.replay.min_size < self.learner.batch_size:
            raise ConfigError("replay.min_size must be at least learner.batch_size")
        if min(self.offline.updates, self.offline.log_every, self.offline.checkpoint_every) < 1:
            raise ConfigError("offline: updates, log_every and checkpoint_every must be >= 1")
        if self.device not in ("auto", "cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ConfigError("device must be auto, cpu or cuda[:N]")

    def torch_device(self) -> str:
        return str(default_device()) if self.device == "auto" else self.device


def learner_config(preset: str = BASE_PRESET, **changes: Any) -> LearnerConfig:
    """A preset's learner section with ``changes``, for code that builds a learner by itself (tests, benchmarks)."""
    return _section(LearnerConfig, {**load_preset(preset)["learner"], **changes}, "learner")


def build_config(preset: str = "paper", overrides: list[str] | None = None, **explicit: Any) -> TrainConfig:
    """A preset (its env completed, :func:`~socialdqn_agent.presets.load_new_config`), then
    ``section.key=value`` overrides, then explicit CLI flags (None = not given)."""
    data = load_new_config(preset)
    for assignment in overrides or []:
        apply_override(data, assignment)
    for key, value in explicit.items():
        if value is not None:
            data[key] = value
    return TrainConfig.from_dict(data)


def dump_yaml(data: dict[str, Any]) -> str:
    return yaml.safe_dump(data, sort_keys=False)
