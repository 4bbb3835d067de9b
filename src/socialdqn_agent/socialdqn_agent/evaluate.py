"""The paper's evaluation protocol (paper §6.3; ``docs/reference-implementation.md`` §3), scripted
instead of repeated by hand (flaw 13 of ``docs/reference-implementation.md`` §5).

Each run is ``steps`` consecutive steps with the environment reset on episode end. As in the paper
the -1 time-out reward is left out of the return (``mean_return``); the return with it is reported
beside (``mean_return_with_timeout``). Successes are counted from the touch and gaze events, never
from the reward's sign (flaw 7). Any camera style may render the evaluation (``env.camera_style``):
the world, its seeds and the protocol stay the same, so returns in two styles are comparable.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.styles import FLAT
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES
from socialdqn_common.reward import RewardTable
from tqdm import tqdm

from socialdqn_agent.checkpoint import load_checkpoint, network_from_checkpoint, recorded_config, resolve_checkpoint
from socialdqn_agent.config import TrainConfig
from socialdqn_agent.learner import default_device
from socialdqn_agent.metrics import new_event_counts, record_events
from socialdqn_agent.policy import EpsilonSchedule, Policy
from socialdqn_agent.runs import metrics_name, read_metrics, write_metrics

EVAL_SEED_OFFSET = 10_000  # evaluation seeds never coincide with the training seed
EMOTION_TABLE_SEED_OFFSET = 20_000  # emotion-only's table is measured on other episodes than it is judged on


def greedy_policy(network, device: str = "cpu"):
    policy = Policy(network, EpsilonSchedule(), device=device)
    return lambda obs: int(np.argmax(policy.q_values(obs["frames"], obs["emotion"])))


def random_policy(rng: np.random.Generator):
    return lambda obs: int(rng.integers(0, len(ACTIONS)))


def emotion_table(env_config: SimConfig, rewards: RewardTable, runs: int = 5, steps: int = 500,
                  seed: int = 0) -> dict[str, dict[str, Any]]:
    """Mean immediate reward (time-out penalty excluded) per observed emotion class and action.

    Measured from the simulator: the random policy for ``runs`` x ``steps`` steps on episodes
    seeded apart from the evaluation's. Rendered flat whatever ``env_config`` says: no frame is
    looked at, and every style runs the same world.
    """
    offset = seed + EMOTION_TABLE_SEED_OFFSET
    flat = replace(env_config, camera_style=FLAT)
    result = run_protocol("random", random_policy(np.random.default_rng(offset)), flat, rewards, runs, steps,
                          seed=offset, progress=False)
    return result["by_emotion"]


def emotion_only_actions(table: dict[str, dict[str, Any]]) -> dict[str, str]:
    """The best fixed action per emotion class: highest mean immediate reward in ``table``.

    Ties go to the earlier action of ``ACTIONS``; a class the measurement never met takes the
    action best over all classes.
    """
    def best(means: dict[str, float | None]) -> str:
        return ACTIONS[int(np.argmax([-np.inf if means[a] is None else means[a] for a in ACTIONS]))]

    def pooled(action: str) -> float | None:
        rows = [row for row in table.values() if row["actions"][action]]
        count = sum(row["actions"][action] for row in rows)
        return sum(row["actions"][action] * row["mean_reward"][action] for row in rows) / count if count else None

    overall = best({a: pooled(a) for a in ACTIONS})
    return {name: best(row["mean_reward"]) if any(row["actions"].values()) else overall
            for name, row in table.items()}


def emotion_only_policy(actions: dict[str, str], num_classes: int):
    """Acts on the emotion input alone: the one-hot's class -> its fixed action."""
    choice = [ACTIONS.index(actions[name]) for name in CLASS_NAMES[num_classes]]
    return lambda obs: choice[int(np.argmax(obs["emotion"]))]


def emotion_only(env_config: SimConfig, rewards: RewardTable, runs: int = 5, steps: int = 500, seed: int = 0):
    """The emotion-only floor, measured for this world: its policy, and the table and actions behind it."""
    table = emotion_table(env_config, rewards, runs, steps, seed)
    actions = emotion_only_actions(table)
    return emotion_only_policy(actions, env_config.num_emotion_classes), {"emotion_table": table,
                                                                         "emotion_actions": actions}


def named_policy(name: str, checkpoint: dict[str, Any], env_config: SimConfig, rewards: RewardTable, runs: int,
                 steps: int, seed: int, device: str = "cpu"):
    """One of ``runs.POLICIES`` for a loaded checkpoint in this world: its act function, and what it records
    beside its results (the emotion-only floor's table and choices; nothing for the others)."""
    if name == "greedy":
        network, _ = network_from_checkpoint(checkpoint, device, expect_emotions=env_config.num_emotion_classes)
        return greedy_policy(network, device), {}
    if name == "emotion-only":
        return emotion_only(env_config, rewards, runs, steps, seed=seed)
    return random_policy(np.random.default_rng(seed)), {}


def run_protocol(policy_name: str, act, env_config: SimConfig, rewards: RewardTable, runs: int = 5,
                 steps: int = 500, seed: int = 0, progress: bool = True, env: SocialEnv | None = None
                 ) -> dict[str, Any]:
    """The protocol's episodes with ``act`` choosing; in ``env`` if given (a subclass that also renders another
    style, built from ``env_config`` and ``rewards``), else in a fresh :class:`SocialEnv`."""
    env = env or SocialEnv(env_config, rewards)
    returns, returns_with_timeout = [], []
    counts = new_event_counts()
    episodes = 0
    actions = dict.fromkeys(ACTIONS, 0)
    classes = CLASS_NAMES[env_config.num_emotion_classes]
    per_class = np.zeros((len(classes), len(ACTIONS)), np.int64)
    reward_sums = np.zeros((len(classes), len(ACTIONS)))
    bar = tqdm(total=runs * steps, disable=not progress, desc=f"evaluate[{policy_name}]", unit="step")
    for run in range(runs):
        obs, _ = env.reset(seed=seed + EVAL_SEED_OFFSET + run)
        total = total_with_timeout = 0.0
        for _ in range(steps):
            action = act(obs)
            observed = int(np.argmax(obs["emotion"]))
            obs, reward, terminated, truncated, info = env.step(action)
            per_class[observed, action] += 1
            reward_sums[observed, action] += info["action_reward"]
            total += info["action_reward"]
            total_with_timeout += reward
            actions[ACTIONS[action]] += 1
            record_events(counts, ACTIONS[action], info)
            if terminated or truncated:
                episodes += 1
                obs, _ = env.reset()
            bar.update(1)
        returns.append(total)
        returns_with_timeout.append(total_with_timeout)
    bar.close()
    return {
        "policy": policy_name,
        "style": env_config.camera_style,
        "runs": runs,
        "steps_per_run": steps,
        "returns": [round(r, 4) for r in returns],
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns, ddof=1)) if runs > 1 else 0.0,
        "mean_return_with_timeout": float(np.mean(returns_with_timeout)),
        "std_return_with_timeout": float(np.std(returns_with_timeout, ddof=1)) if runs > 1 else 0.0,
        **counts,
        "episodes": episodes,
        "actions": actions,
        "by_emotion": {  # the observed class each action was chosen on
            name: {"actions": dict(zip(ACTIONS, per_class[i].tolist(), strict=True)),
                   "mean_reward": {a: round(float(reward_sums[i, j] / per_class[i, j]), 6) if per_class[i, j] else None
                                   for j, a in enumerate(ACTIONS)}}
            for i, name in enumerate(classes)},
    }


@contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Evaluate with ``threads`` torch threads, then give the caller (e.g. a training loop) its own back."""
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


@dataclass(frozen=True)
class EvaluationTarget:
    """A run's checkpoint loaded for the protocol, in the style it is to be evaluated in."""

    metrics_path: Path  # where `socialdqn evaluate` records the results: the run's file for that style
    checkpoint: dict[str, Any]
    config: TrainConfig
    env: SimConfig  # the run's world, rendered in the evaluated style
    device: str

    @property
    def trained_style(self) -> str:
        return self.config.env.camera_style


def load_target(run: str | Path, style: str | None = None, device: str | None = None) -> EvaluationTarget:
    """A run folder's (or checkpoint file's) network and world, in ``style`` (default: the run's own), on
    ``device`` (default: the first CUDA device, else the CPU)."""
    checkpoint = resolve_checkpoint(run)
    device = device or str(default_device())
    data = load_checkpoint(checkpoint, device)
    config = TrainConfig.from_dict(recorded_config(data, str(checkpoint)))
    env = replace(config.env, camera_style=style or config.env.camera_style)
    return EvaluationTarget(checkpoint.parent / metrics_name(env.camera_style, config.env.camera_style), data,
                            config, env, device)


def evaluate_policies(target: EvaluationTarget, policies: Sequence[str], runs: int | None = None,
                      steps: int | None = None, seed: int = 0, threads: int = 1, progress: bool = True,
                      on_result: Callable[[str, dict[str, Any]], None] | None = None) -> dict[str, dict[str, Any]]:
    """The protocol for each policy (default runs and steps: the run's config), each result passed to
    ``on_result`` as soon as it is in; nothing is written."""
    config = target.config
    runs = runs or config.evaluation.runs
    steps = steps or config.evaluation.steps
    results = {}
    with torch_threads(threads):
        for policy in policies:
            act, extra = named_policy(policy, target.checkpoint, target.env, config.rewards, runs, steps, seed,
                                      target.device)
            result = run_protocol(policy, act, target.env, config.rewards, runs, steps, seed=seed, progress=progress)
            results[policy] = {**result, **extra, "seed": seed}  # with runs and steps_per_run: its protocol
            if on_result is not None:
                on_result(policy, results[policy])
    return results


def protocol(result: dict[str, Any]) -> tuple[Any, Any, Any]:
    """What makes two results comparable: runs, steps per run and the evaluation seed (None in results
    recorded before the seed was)."""
    return result["runs"], result["steps_per_run"], result.get("seed")


def record_results(target: EvaluationTarget, results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Merge results into the run's metrics file for their style (other policies' results kept); the whole file."""
    run_dir, name = target.metrics_path.parent, target.metrics_path.name
    metrics = {**read_metrics(run_dir, name), **results}
    write_metrics(run_dir, metrics, name)
    return metrics
