"""Offline training: the DQN learner on a fixed dataset of transitions recorded by the node graph.

No environment is stepped: the bags are the only experience. The run folder has the same shape
as ``socialdqn train`` (config.yaml, checkpoint.pt, metrics.json), so ``socialdqn evaluate`` and
``report`` work on it; the log is ``offline_log.csv`` (one row per ``offline.log_every`` updates).

``--init RUN`` fine-tunes a trained network on the bags (the robot's case: a policy trained in
simulation, then on what the robot recorded). Both networks start from the run's online network,
which is the policy it acts with (its target network lags by its own schedule); the optimizer starts
fresh, since Adam's moment estimates belong to the old data and its saved state would also bring
back the old learning rate over ``learner.lr``. The source's path and sha256 are recorded as
``init`` in config.yaml and in the checkpoint's train_state.

config.yaml's ``env`` is the world ``socialdqn evaluate`` runs the policy in, not where its data came
from: that is ``bag_sources``, each bag's world as it recorded it (the simulator, with the image styles
and face-labelling rules its ground truth names, or unknown where it has none, as a robot's), and
``learned_from``, how the faces were labelled in everything the network learned from, ``--init``'s
source included (socialdqn_agent.face_labels), which the agent node reports at startup.
"""

from __future__ import annotations

import csv
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from socialdqn_common.emotions import one_hot
from socialdqn_common.files import atomic_write_text
from socialdqn_common.provenance import UNRECORDED
from socialdqn_common.state import FRAME_INTERVAL_S, same_spacing
from socialdqn_data.dataset import BagSource, Step, load_steps

from socialdqn_agent.checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    load_recorded,
    network_from_checkpoint,
    network_header,
    network_meta,
    save_checkpoint,
)
from socialdqn_agent.config import TrainConfig, dump_yaml
from socialdqn_agent.face_labels import LearnedFrom, learned_from
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.presets import ConfigError
from socialdqn_agent.replay import ReplayBuffer
from socialdqn_agent.runs import CONFIG_NAME, git_commit, read_metrics, write_metrics
from socialdqn_agent.train import seed_everything

OFFLINE_LOG = "offline_log.csv"
OFFLINE_FIELDS = ["updates", "loss", "q_mean", "samples_per_s", "wall_s"]


def build_replay(steps: list[Step], frames: dict[int, np.ndarray], num_emotions: int, seed: int = 0
                 ) -> tuple[ReplayBuffer, int]:
    """A replay buffer holding every step; a chain breaks where a step's state is not the last next_state."""
    chains = 0
    previous: Step | None = None
    starts = []
    for step in steps:
        same_episode = previous is not None and (previous.bag, previous.run, previous.episode) == (
            step.bag, step.run, step.episode)
        start = (not same_episode
                 or previous.next_state != step.state or previous.terminated or previous.truncated)
        starts.append(start)
        chains += start
        previous = step
    replay = ReplayBuffer(max(1, len(steps)), num_emotions, storage="lz4", seed=seed)  # capacity transitions fit

    def state(stamps: tuple[int, ...]) -> np.ndarray:
        return np.stack([frames[s] for s in stamps])

    for step, start in zip(steps, starts, strict=True):
        if start:
            replay.start_episode(state(step.state), one_hot(step.state_emotion, num_emotions))
        replay.add(step.action, step.reward, state(step.next_state), one_hot(step.next_emotion, num_emotions),
                   step.terminated, step.truncated)
    return replay, chains


@dataclass(frozen=True)
class InitWeights:
    """A trained online network to fine-tune, and the record of which file it came from."""

    model: dict[str, torch.Tensor]
    record: dict[str, str]  # checkpoint: its absolute path; sha256: of the file, as sha256sum prints it
    learned_from: LearnedFrom  # where its face labels came from, which the fine-tuned run's learned_from goes on from


def load_init(run_or_checkpoint: str | Path, config: TrainConfig) -> InitWeights:
    """The online weights of a run folder or checkpoint file, refused unless they fit ``config``'s network."""
    data, record = load_recorded(run_or_checkpoint, "--init")
    path = record["checkpoint"]
    meta = network_header(data)
    kinds = {True: "a social", False: "an image-only (--no-social)"}
    if bool(meta["social"]) != config.social:
        raise CheckpointError(f"--init {path} is {kinds[bool(meta['social'])]} network, but this run trains "
                              f"{kinds[config.social]} one: give the same --no-social choice as the source run")
    emotions = config.env.num_emotion_classes
    if meta["num_emotions"] != emotions:
        raise CheckpointError(f"--init {path} was trained with {meta['num_emotions']} emotion classes, this run "
                              f"has {emotions}: --set env.num_emotion_classes={meta['num_emotions']} to match it")
    network_from_checkpoint(data, "cpu", emotions)  # the frame input and the weights themselves fit
    env = data["config"].get("env") if isinstance(data.get("config"), dict) else None
    try:
        learned_s = float((env if isinstance(env, dict) else {}).get("frame_interval_s", FRAME_INTERVAL_S))
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"--init {path}: its env.frame_interval_s is not a number ({error})") from error
    if not (learned_s > 0 and same_spacing(learned_s, config.env.frame_interval_s)):
        raise CheckpointError(f"--init {path} learned from frames {learned_s:g} s apart, this run's "
                              f"env.frame_interval_s is {config.env.frame_interval_s:g} s: --set "
                              f"env.frame_interval_s={learned_s:g} to go on at its spacing")
    try:  # a source without a config can still be fine-tuned (its network fits); what its faces meant is unknown
        history = learned_from(data["config"]) if isinstance(data.get("config"), dict) else LearnedFrom(UNRECORDED)
    except ValueError as error:
        raise CheckpointError(f"--init {path}: {error}") from error
    return InitWeights(data["model"], record, history)


def _check_spacing(sources: list[BagSource], interval_s: float) -> None:
    """Refuse bags whose states' frames are spaced otherwise than the run's ``env.frame_interval_s``: the
    agent acts at that spacing, so a network trained on 0.125 s states would be driven with 1 s ones."""
    for source in sources:
        spacing = source.frame_interval_s
        if spacing is not None and not same_spacing(spacing, interval_s):
            raise ConfigError(f"{source.bag}: its states' frames are {spacing:g} s apart, but env.frame_interval_s "
                              f"is {interval_s:g} s, the spacing the agent will act at: train with --set "
                              f"env.frame_interval_s={spacing:g} (and bags of that spacing only)")


def initial_learner(config: TrainConfig, init: InitWeights | None = None) -> DQNLearner:
    """A fresh learner; with ``init``, its online and target networks hold the trained weights."""
    learner = DQNLearner(config.learner, config.social, config.env.num_emotion_classes, config.torch_device())
    if init is not None:
        learner.online.load_state_dict(init.model)
        learner.target.load_state_dict(init.model)
    return learner


def train_offline(config: TrainConfig, bags: list[Path], run_dir: Path, progress: bool = True,
                  init: InitWeights | None = None) -> Path:
    """Train (or, with ``init``, fine-tune) on the bags' transitions; returns the checkpoint's path."""
    from tqdm import tqdm

    seed_everything(config.seed)
    bags = [Path(b).resolve() for b in bags]
    config.raw["git_commit"] = git_commit()
    config.raw["bags"] = [str(b) for b in bags]
    config.raw["init"] = init.record if init is not None else None
    atomic_write_text(run_dir / CONFIG_NAME, dump_yaml(config.raw))
    num_emotions = config.env.num_emotion_classes
    steps, frames, report = load_steps(bags, num_emotions, config.rewards, config.env.frame_size, progress)
    # env says which world the run is evaluated in; what it learned from is what its bags recorded
    config.raw["bag_sources"] = [asdict(source) for source in report.sources]
    _check_spacing(report.sources, config.env.frame_interval_s)
    history = init.learned_from if init is not None else LearnedFrom(None)
    taught = [source for source in config.raw["bag_sources"] if source["steps"]]  # not bags of dropped steps only
    config.raw["learned_from"] = history.then_on(taught).to_dict()
    atomic_write_text(run_dir / CONFIG_NAME, dump_yaml(config.raw))
    replay, chains = build_replay(steps, frames, num_emotions, config.seed)
    report.episodes = chains
    if len(steps) < config.learner.batch_size:  # with the reasons, so the user sees what the bags lacked
        raise ConfigError(f"only {len(steps)} usable transitions; need at least a batch "
                          f"({config.learner.batch_size}): {report.summary()}")
    del frames
    print(report.summary())
    offline = config.offline
    samples = offline.updates * config.learner.batch_size
    draws = samples / len(steps)
    # a small bag is replayed many times over: the first figure to read when fine-tuning overfits
    print(f"{offline.updates} updates of {config.learner.batch_size} draw each transition about {draws:.1f} times")
    learner = initial_learner(config, init)
    losses, q_means = [], []
    started = time.perf_counter()
    last_log = (0, started)

    def save(updates: int) -> None:
        save_checkpoint(run_dir / CHECKPOINT_NAME, model_state=learner.online.state_dict(),
                        meta=network_meta(config.social, num_emotions), learner=learner.state_dict(),
                        train_state={"offline": True, "updates": updates, "transitions": len(steps),
                                     "wall_s": time.perf_counter() - started, "init": config.raw["init"]},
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
                          "draws_per_transition": round(draws, 2),
                          "wall_s": round(wall, 2),
                          "samples_per_s": round(samples / wall, 1)}
    write_metrics(run_dir, metrics)
    return run_dir / CHECKPOINT_NAME
