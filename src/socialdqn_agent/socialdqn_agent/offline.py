"""Offline training: the DQN learner on a fixed dataset of transitions recorded by the node graph.

No environment is stepped: the bags are the only experience. The run folder has the same shape
as ``socialdqn train`` (config.yaml, checkpoint.pt, metrics.json), so ``socialdqn evaluate`` and
``report`` work on it; the log is ``offline_log.csv`` (one row per ``offline.log_every`` updates).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from socialdqn_agent.checkpoint import CHECKPOINT_NAME, network_meta, save_checkpoint
from socialdqn_agent.config import ConfigError, TrainConfig, dump_yaml
from socialdqn_agent.dataset import build_replay, load_steps
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.runs import CONFIG_NAME, atomic_write_text, git_commit, read_metrics, write_metrics
from socialdqn_agent.train import seed_everything

OFFLINE_LOG = "offline_log.csv"
OFFLINE_FIELDS = ["updates", "loss", "q_mean", "samples_per_s", "wall_s"]


def train_offline(config: TrainConfig, bags: list[Path], run_dir: Path, progress: bool = True) -> Path:
    from tqdm import tqdm

    seed_everything(config.seed)
    config.raw["git_commit"] = git_commit()
    config.raw["bags"] = [str(Path(b).resolve()) for b in bags]
    atomic_write_text(run_dir / CONFIG_NAME, dump_yaml(config.raw))
    num_emotions = config.env.num_emotion_classes
    steps, frames, report = load_steps(bags, num_emotions, config.rewards, config.env.frame_size, progress)
    if len(steps) < config.learner.batch_size:
        raise ConfigError(f"only {len(steps)} usable transitions; need at least a batch "
                          f"({config.learner.batch_size})")
    replay, chains = build_replay(steps, frames, num_emotions, config.seed)
    report.episodes = chains
    del frames
    print(report.summary())
    learner = DQNLearner(config.learner, config.social, num_emotions, config.torch_device())
    offline = config.offline
    losses, q_means = [], []
    started = time.perf_counter()
    last_log = (0, started)

    def save(updates: int) -> None:
        save_checkpoint(run_dir / CHECKPOINT_NAME, model_state=learner.online.state_dict(),
                        meta=network_meta(config.social, num_emotions), learner=learner.state_dict(),
                        train_state={"offline": True, "updates": updates, "transitions": len(steps),
                                     "wall_s": time.perf_counter() - started},
                        config=config.raw)

    with open(run_dir / OFFLINE_LOG, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=OFFLINE_FIELDS)
        writer.writeheader()
        bar = tqdm(total=offline.updates, disable=not progress, unit="upd", desc="train-offline", dynamic_ncols=True)
        for update in range(1, offline.updates + 1):
            stats = learner.update(replay.sample(config.learner.batch_size))
            losses.append(stats["loss"])
            q_means.append(stats["q_mean"])
            bar.update(1)
            if update % offline.log_every == 0 or update == offline.updates:
                now = time.perf_counter()
                rate = (update - last_log[0]) * config.learner.batch_size / (now - last_log[1])
                last_log = (update, now)
                writer.writerow({"updates": update, "loss": round(float(np.mean(losses)), 6),
                                 "q_mean": round(float(np.mean(q_means)), 5), "samples_per_s": round(rate, 1),
                                 "wall_s": round(now - started, 2)})
                handle.flush()
                bar.set_postfix(loss=f"{np.mean(losses):.4f}", q=f"{np.mean(q_means):+.3f}")
                losses.clear()
                q_means.clear()
            if update % offline.checkpoint_every == 0 or update == offline.updates:
                save(update)
        bar.close()
    wall = time.perf_counter() - started
    metrics = read_metrics(run_dir)
    metrics["offline"] = {**report.to_dict(), "episode_chains": chains, "updates": offline.updates,
                          "wall_s": round(wall, 2),
                          "samples_per_s": round(offline.updates * config.learner.batch_size / wall, 1)}
    write_metrics(run_dir, metrics)
    return run_dir / CHECKPOINT_NAME
