"""Shared helpers for the benchmarks: machine description, a median timer and a run folder's config."""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from sim_human.env import SocialEnv
from socialdqn_agent.config import TrainConfig
from socialdqn_agent.replay import ReplayBuffer
from socialdqn_agent.runs import CONFIG_NAME


def machine() -> str:
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as handle:
            cpu = next(line.split(":", 1)[1].strip() for line in handle if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def run_config(run: Path) -> dict[str, Any]:
    """The config a run folder records (``{}`` if empty)."""
    return yaml.safe_load((run / CONFIG_NAME).read_text()) or {}


def trained_style(run: Path) -> str:
    """The camera style a run trained in, read by the config loader ``socialdqn evaluate`` uses, so a
    config that names none gets the same default."""
    return TrainConfig.from_dict(run_config(run)).env.camera_style


def median_time(fn: Callable[[], object], repeats: int, warmup: int = 2) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def fill_replay(buffer: ReplayBuffer, transitions: int, seed: int = 0) -> None:
    """Fill a replay buffer with simulator experience under a random policy."""
    env = SocialEnv()
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    buffer.start_episode(obs["frames"], obs["emotion"])
    for _ in range(transitions):
        action = int(rng.integers(4))
        obs, reward, terminated, truncated, _ = env.step(action)
        buffer.add(action, reward, obs["frames"], obs["emotion"], terminated, truncated)
        if terminated or truncated:
            obs, _ = env.reset()
            buffer.start_episode(obs["frames"], obs["emotion"])
