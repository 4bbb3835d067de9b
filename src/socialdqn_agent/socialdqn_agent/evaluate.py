"""The paper's evaluation protocol (§6.3), scripted instead of repeated by hand (flaw 13).

Each run is ``steps`` consecutive steps with the environment reset on episode end. As in the paper
the -1 time-out reward is left out of the return (``mean_return``); the return with it is reported
beside (``mean_return_with_timeout``). Successes are counted from the touch and gaze events, never
from the reward's sign (flaw 7).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.reward import RewardTable
from sim_human.robot import ACTIONS
from tqdm import tqdm

from socialdqn_agent.metrics import new_event_counts, record_events
from socialdqn_agent.policy import EpsilonSchedule, Policy

POLICIES = ("greedy", "random")
EVAL_SEED_OFFSET = 10_000  # evaluation seeds never coincide with the training seed


def greedy_policy(network, device: str = "cpu"):
    policy = Policy(network, EpsilonSchedule(), device=device)
    return lambda obs: int(np.argmax(policy.q_values(obs["frames"], obs["emotion"])))


def random_policy(rng: np.random.Generator):
    return lambda obs: int(rng.integers(0, len(ACTIONS)))


def run_protocol(policy_name: str, act, env_config: SimConfig, rewards: RewardTable, runs: int = 5,
                 steps: int = 500, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    env = SocialEnv(env_config, rewards)
    returns, returns_with_timeout = [], []
    counts = new_event_counts()
    episodes = 0
    actions = dict.fromkeys(ACTIONS, 0)
    bar = tqdm(total=runs * steps, disable=not progress, desc=f"evaluate[{policy_name}]", unit="step")
    for run in range(runs):
        obs, _ = env.reset(seed=seed + EVAL_SEED_OFFSET + run)
        total = total_with_timeout = 0.0
        for _ in range(steps):
            action = act(obs)
            obs, reward, terminated, truncated, info = env.step(action)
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
    }
