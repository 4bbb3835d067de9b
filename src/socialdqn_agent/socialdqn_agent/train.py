"""In-process training against the simulated human: one actor, one learner, no threads.

The reference ran 10 unlocked worker threads on one network (flaw 6 of ``docs/reference-implementation.md`` §5). Here
a single loop acts, stores and learns, with the update-to-data ratio set by ``updates`` in the preset and logged.
"""

from __future__ import annotations

import csv
import random
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch
import yaml
from sim_human.env import SocialEnv
from socialdqn_common.actions import ACTIONS
from socialdqn_common.files import atomic_write_text
from tqdm import tqdm

from socialdqn_agent.checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    load_checkpoint,
    network_header,
    network_meta,
    numpy_rng_state,
    save_checkpoint,
    set_numpy_rng_state,
)
from socialdqn_agent.config import TrainConfig, dump_yaml
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.metrics import EVENT_KEYS, new_event_counts, record_events
from socialdqn_agent.replay import ReplayBuffer, ReplayFileError, saved_files
from socialdqn_agent.runs import CONFIG_NAME, LOG_NAME, REPLAY_PATTERN, git_commit, link_latest, truncate_log

LOG_FIELDS = ["episode", "steps", "return", "emotion_group", "epsilon", "global_step", "updates", "loss",
              *[f"n_{a}" for a in ACTIONS], *EVENT_KEYS,
              "terminated", "wall_s"]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


class Trainer:
    def __init__(self, config: TrainConfig, run_dir: Path) -> None:
        self.config = config
        self.run_dir = run_dir
        seed_everything(config.seed)
        self.env = SocialEnv(config.env, config.rewards)
        self.learner = DQNLearner(config.learner, config.social, config.env.num_emotion_classes,
                                  config.torch_device())
        replay = config.replay
        self.replay = ReplayBuffer(replay.capacity, config.env.num_emotion_classes, storage=replay.storage,
                                   memmap_path=run_dir / "replay.frames" if replay.storage == "memmap" else None,
                                   seed=config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.episode = 0
        self.global_step = 0
        self.wall_offset = 0.0
        self._t0 = time.perf_counter()
        self._env_seeded = False

    def _elapsed(self) -> float:
        """Training wall time, including the time before a resume."""
        return self.wall_offset + time.perf_counter() - self._t0

    # --- persistence ---
    def save(self) -> None:
        """Replay first, under this checkpoint's own name; then the checkpoint; then older replays go.

        A run killed between the two writes still has its previous checkpoint and matching replay.
        """
        replay_name = REPLAY_PATTERN.format(episode=self.episode)
        self.replay.save(self.run_dir / replay_name)
        save_checkpoint(
            self.run_dir / CHECKPOINT_NAME,
            model_state=self.learner.online.state_dict(),
            meta=network_meta(self.config.social, self.config.env.num_emotion_classes),
            learner=self.learner.state_dict(),
            train_state={
                "episode": self.episode,
                "global_step": self.global_step,
                "wall_s": self._elapsed(),
                "replay_file": replay_name,
                "env_rng": self.env.rng.getstate(),
                "renderer": self.env.renderer.get_state(),
                "actor_rng": self.rng.bit_generator.state,
                "torch_rng": torch.get_rng_state(),
                "python_rng": random.getstate(),
                "numpy_rng": numpy_rng_state(),
            },
            config=self.config.raw,
        )
        keep = saved_files(self.run_dir / replay_name)
        for old in self.run_dir.glob(REPLAY_PATTERN.split("{")[0] + "*"):
            if old not in keep:
                old.unlink()

    def restore(self) -> None:
        data = load_checkpoint(self.run_dir / CHECKPOINT_NAME, str(self.learner.device))
        if "episode" not in data.get("train_state", {}):  # train-offline and distill write no episodes
            raise CheckpointError(f"cannot resume {self.run_dir}: its checkpoint was not written by socialdqn train "
                                  "(an offline or distilled run starts again instead)")
        network_header(data)  # the network goes on learning from the frames it learned from
        self.learner.load_state_dict(data["learner"])
        state = data["train_state"]
        self.episode, self.global_step = int(state["episode"]), int(state["global_step"])
        self.wall_offset = float(state["wall_s"])
        self.env.rng.setstate(state["env_rng"])
        if "renderer" in state:
            self.env.renderer.set_state(state["renderer"])
        else:  # an older checkpoint: a stream of its own, seeded from the world's, so the resume repeats
            self.env.renderer.seed(random.Random(repr(state["env_rng"])).randrange(2**32))
        self.rng.bit_generator.state = state["actor_rng"]
        torch.set_rng_state(state["torch_rng"])
        random.setstate(state["python_rng"])
        set_numpy_rng_state(state["numpy_rng"])
        try:
            self.replay.load(self.run_dir / state["replay_file"])
        except ReplayFileError as error:
            raise CheckpointError(f"cannot resume from {self.run_dir}: {error}") from error
        self._env_seeded = True
        truncate_log(self.run_dir / LOG_NAME, LOG_FIELDS, "episode", self.episode)

    # --- the loop ---
    def _learn(self, times: int, losses: list[float]) -> None:
        if self.replay.added < self.config.replay.min_size:
            return
        for _ in range(times):
            stats = self.learner.update(self.replay.sample(self.config.learner.batch_size))
            losses.append(stats["loss"])

    def run_episode(self) -> dict:
        cfg = self.config
        if self._env_seeded:
            obs, info = self.env.reset()
        else:
            obs, info = self.env.reset(seed=cfg.seed)
            self._env_seeded = True
        self.replay.start_episode(obs["frames"], obs["emotion"])
        counts = dict.fromkeys(ACTIONS, 0)
        events = new_event_counts()
        losses: list[float] = []
        total, steps, terminated = 0.0, 0, False
        while True:
            epsilon = cfg.exploration.epsilon(self.episode, self.global_step)
            action, _ = self.learner.act(obs["frames"], obs["emotion"], epsilon, self.rng)
            obs, reward, terminated, truncated, info = self.env.step(action)
            self.replay.add(action, reward, obs["frames"], obs["emotion"], terminated, truncated)
            total += reward
            steps += 1
            self.global_step += 1
            counts[ACTIONS[action]] += 1
            record_events(events, ACTIONS[action], info)
            if cfg.updates.every == "step" and self.global_step % cfg.updates.interval == 0:
                self._learn(cfg.updates.count, losses)
            if terminated or truncated:
                break
        self.episode += 1
        if cfg.updates.every == "episode" and self.episode % cfg.updates.interval == 0:
            self._learn(cfg.updates.count, losses)
        return {
            "episode": self.episode, "steps": steps, "return": round(total, 4),
            "emotion_group": info["emotion_group"], "epsilon": round(epsilon, 5),
            "global_step": self.global_step, "updates": self.learner.learn_calls,
            "loss": round(float(np.mean(losses)), 6) if losses else "",
            **{f"n_{a}": counts[a] for a in ACTIONS}, **events, "terminated": int(terminated),
            "wall_s": round(self._elapsed(), 2),
        }

    def train(self, progress: bool = True) -> Path:
        cfg = self.config
        self._t0 = time.perf_counter()
        log_path = self.run_dir / LOG_NAME
        new_log = not log_path.exists()
        recent: deque[float] = deque(maxlen=100)
        with open(log_path, "a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=LOG_FIELDS)
            if new_log:
                writer.writeheader()
            bar = tqdm(total=cfg.episodes, initial=self.episode, disable=not progress, unit="ep",
                       dynamic_ncols=True, desc=f"train[{cfg.preset}]")
            while self.episode < cfg.episodes:
                row = self.run_episode()
                writer.writerow(row)
                handle.flush()
                recent.append(row["return"])
                bar.update(1)
                bar.set_postfix(eps=f"{row['epsilon']:.3f}", avg100=f"{np.mean(recent):+.3f}",
                                updates=row["updates"])
                if self.episode % cfg.checkpoint_every == 0 or self.episode == cfg.episodes:
                    self.save()
            bar.close()
        return self.run_dir / CHECKPOINT_NAME


def start_run(config: TrainConfig, run_dir: Path) -> Trainer:
    """Write the config actually used (with git commit and seed) before training starts."""
    config.raw["git_commit"] = git_commit()
    atomic_write_text(run_dir / CONFIG_NAME, dump_yaml(config.raw))
    return Trainer(config, run_dir)


def resume_run(run_dir: Path) -> Trainer:
    """Continue a killed run from its last checkpoint, with its own config."""
    data = yaml.safe_load((run_dir / CONFIG_NAME).read_text())
    trainer = Trainer(TrainConfig.from_dict(data), run_dir)
    trainer.restore()
    link_latest(run_dir)
    return trainer
