"""Distillation across renderers: a student learns a trained teacher's Q-values from another camera style.

Reinforcement learning in the randomized style learns slowly, since the reward must teach the image
half to find the person in pictures that change every episode; in the flat style it learns fast, and
what it learns reads the flat renderer (docs/transfer.md). Distillation splits the two: the world is
rendered twice per frame (:class:`sim_human.paired.PairedEnv`), the teacher labels every state with
its Q-values from the picture it knows, and the student regresses them from its own picture (mean
squared error over all four actions, as in Rusu et al. 2016, "Policy distillation", which keeps them
usable as Q-values), shifted and under autocast as DQN updates are when ``learner.augment`` is shift
and ``learner.precision`` bf16. The student starts from the teacher's weights and acts
(epsilon-greedy), so it is taught on the states its own policy reaches (DAgger, Ross et al. 2011).
With ``distill.ema`` the checkpoint holds a moving average of the student's weights instead of its
last ones (:class:`Distiller`).

The run folder has the shape of ``socialdqn train``'s (config.yaml, checkpoint.pt; the log is
``distill_log.csv``), so ``socialdqn evaluate``, ``aggregate`` and the agent node read it as they read
any run. The teacher's path, sha256 and style are recorded as ``teacher`` in config.yaml.

A killed distillation resumes (:func:`resume_distillation`) from its last checkpoint, written every
``distill.log_every`` steps: the student, its optimizer, the counts and the exploration, sampling and
torch streams, with ``distill.ema`` the average beside the student's own weights, and every action
taken (each resume is recorded with its step and commit as ``train_state.resumed``). The labelled
states (about 2.5 GB) are not saved: the world is seeded and no style draws from the actions' streams,
so replaying the recorded actions rebuilds the episode in progress and the states the ring held, and
the resumed run is the uninterrupted one (bit for bit on the CPU with the same torch build and
threads; the replay's time counts in ``wall_s``). A digest of the last state's pictures, saved beside
the actions, tells if the replay reached another world, as a changed simulator would give; that
resume is refused. The teacher's labels are computed again and not checked: another torch build or
device may change their last bits, and the run then goes on as a close, not exact, continuation.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
import yaml
from sim_human.paired import PairedEnv
from socialdqn_common.actions import ACTIONS
from socialdqn_common.files import atomic_write_text
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from socialdqn_agent.checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    load_checkpoint,
    load_recorded,
    network_from_checkpoint,
    network_header,
    network_meta,
    recorded_config,
    save_checkpoint,
)
from socialdqn_agent.config import TrainConfig, dump_yaml
from socialdqn_agent.learner import random_shifts, shift_frames
from socialdqn_agent.policy import explore, state_q_values
from socialdqn_agent.presets import RECORDED_KEYS, ConfigError, apply_override
from socialdqn_agent.runs import CONFIG_NAME, git_commit, truncate_log
from socialdqn_agent.train import seed_everything

Observation = dict[str, np.ndarray]

DISTILL_LOG = "distill_log.csv"
DISTILL_FIELDS = ["steps", "updates", "loss", "agreement", "episodes", "states", "wall_s"]
DEFAULT_STUDENT_STYLE = "randomized"


@dataclass(frozen=True)
class Teacher:
    """A trained run's network (eval mode), its config, and the record of which file it came from."""

    network: torch.nn.Module
    config: TrainConfig
    record: dict[str, str]  # checkpoint (absolute path), sha256 (as sha256sum prints it), camera_style


def load_teacher(run_or_checkpoint: str | Path, device: str = "cpu", option: str = "--teacher") -> Teacher:
    """A trained run's network and config (``option`` names the flag in errors)."""
    data, record = load_recorded(run_or_checkpoint, option, device)
    config = TrainConfig.from_dict(recorded_config(data, f"{option} {record['checkpoint']}"))
    network, _ = network_from_checkpoint(data, device, expect_emotions=config.env.num_emotion_classes)
    return Teacher(network, config, {**record, "camera_style": config.env.camera_style})


def _network_input(config: TrainConfig) -> tuple[bool, int, int, int]:
    env = config.env
    return config.social, env.num_emotion_classes, env.frames_per_state, env.frame_size


def student_config(teacher: Teacher, style: str | None = None, overrides: list[str] | None = None,
                   seed: int | None = None) -> TrainConfig:
    """The teacher's config (its world, rewards, network and evaluation) with the student's camera style
    (default randomized), ``section.key=value`` overrides (e.g. ``distill.steps=20000``) and seed; refused if
    the style is the teacher's, where there is nothing to distil, or an override changes the network's input
    (the student is a copy of the teacher's network) or names the style (``--style`` does)."""
    return _student_config(teacher.config, teacher.record, style, overrides, seed)


def check_student(teacher_config: TrainConfig) -> None:
    """Refuse, before a teacher trains for minutes (``socialdqn train --distill``), the default student
    :func:`student_config` would refuse once it has."""
    _student_config(teacher_config, {"camera_style": teacher_config.env.camera_style}, None, None, None)


def _student_config(teacher_config: TrainConfig, record: dict[str, str], style: str | None,
                    overrides: list[str] | None, seed: int | None) -> TrainConfig:
    style = style or DEFAULT_STUDENT_STYLE
    data = copy.deepcopy(teacher_config.raw)
    for key in RECORDED_KEYS:
        data.pop(key, None)
    for assignment in overrides or []:
        if assignment.split("=", 1)[0].strip() == "env.camera_style":
            raise ConfigError("the student's camera style is --style, not --set env.camera_style")
        apply_override(data, assignment)
    data["env"]["camera_style"] = style
    if seed is not None:
        data["seed"] = seed
    data["teacher"] = record
    config = TrainConfig.from_dict(data)  # refuses the held-out style, as for any training
    if style == record["camera_style"]:
        raise ConfigError(f"the student's style {style!r} is the teacher's: distil into another style")
    if _network_input(config) != _network_input(teacher_config):
        raise ConfigError("the student is a copy of the teacher's network: social, env.num_emotion_classes, "
                          f"env.frames_per_state and env.frame_size must stay {_network_input(teacher_config)}, "
                          f"not {_network_input(config)}")
    return config


class LabelledStates:
    """A ring of (frames, emotion, teacher Q-values), sampled uniformly with its own seeded generator."""

    def __init__(self, capacity: int, frames_shape: tuple[int, ...], num_emotions: int, seed: int) -> None:
        self.frames = np.empty((capacity, *frames_shape), np.uint8)
        self.emotion = np.empty((capacity, num_emotions), np.float32)
        self.q = np.empty((capacity, len(ACTIONS)), np.float32)
        self.capacity, self.added = capacity, 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return min(self.added, self.capacity)

    def add(self, frames: np.ndarray, emotion: np.ndarray, q: np.ndarray) -> None:
        index = self.added % self.capacity
        self.frames[index], self.emotion[index], self.q[index] = frames, emotion, q
        self.added += 1

    def skip(self) -> None:
        """Count a state without storing it: one a later state overwrites before it is sampled (a rebuild's)."""
        self.added += 1

    def sample(self, batch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        index = self.rng.integers(0, len(self), batch)
        return self.frames[index], self.emotion[index], self.q[index]


class Distiller:
    """The student, its optimizer and the update: MSE between its Q-values and the teacher's.

    With ``distill.ema`` the student's weights and BatchNorm statistics are also averaged after every
    update (an exponential moving average, torch's ``AveragedModel``), and :meth:`saved_network` is that
    average: the last weights of a run are one draw of a noisy walk, their recent average is steadier.
    The student still acts with its own weights, so the states it collects, and its updates, are those
    of a run without the average.
    """

    def __init__(self, teacher: Teacher, config: TrainConfig, device: str = "cpu") -> None:
        self.config, self.device = config, torch.device(device)
        self.teacher = teacher.network.to(self.device).eval()
        self.student = copy.deepcopy(self.teacher).to(self.device, memory_format=torch.channels_last)
        self.optimizer = torch.optim.Adam(self.student.parameters(), lr=config.distill.lr)
        decay = config.distill.ema
        self.average = None if decay is None else AveragedModel(
            self.student, multi_avg_fn=get_ema_multi_avg_fn(decay), use_buffers=True)
        self.updates = 0

    def saved_network(self) -> torch.nn.Module:
        """The student a checkpoint holds and is evaluated as: the average with ``distill.ema``, else itself."""
        return self.student if self.average is None else self.average.module

    def weights(self) -> dict[str, Any]:
        """The checkpoint's entries for the student: ``model`` (:meth:`saved_network`) and, with the
        average, the student's own weights as ``student``."""
        own = {} if self.average is None else {"student": self.student.state_dict()}
        return {"model": self.saved_network().state_dict(), **own}

    def averaged(self) -> int:
        return 0 if self.average is None else int(self.average.n_averaged)

    def load_weights(self, checkpoint: dict[str, Any], averaged: int) -> None:
        """Undo :meth:`weights` (and :meth:`averaged`) for a resumed run."""
        self.student.load_state_dict(checkpoint["model" if self.average is None else "student"])
        if self.average is not None:
            self.average.module.load_state_dict(checkpoint["model"])
            self.average.n_averaged.fill_(averaged)

    def teacher_q(self, frames: np.ndarray, emotion: np.ndarray) -> np.ndarray:
        return state_q_values(self.teacher, frames, emotion, self.device)

    def student_q(self, frames: np.ndarray, emotion: np.ndarray) -> np.ndarray:
        self.student.eval()
        return state_q_values(self.student, frames, emotion, self.device)

    def update(self, frames: np.ndarray, emotion: np.ndarray, q: np.ndarray) -> float:
        learner = self.config.learner
        x = torch.from_numpy(frames).to(self.device)
        if learner.augment == "shift":
            x = shift_frames(x, random_shifts(len(frames), learner.augment_pad))
        self.student.train()
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=learner.precision == "bf16"):
            predicted = self.student(x, torch.from_numpy(emotion).to(self.device)).float()
        loss = F.mse_loss(predicted, torch.from_numpy(q).to(self.device))
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if learner.grad_clip is not None:
            torch.nn.utils.clip_grad_norm_(self.student.parameters(), learner.grad_clip)
        self.optimizer.step()
        if self.average is not None:
            self.average.update_parameters(self.student)
        self.updates += 1
        return loss.item()


def resume_distillation(run_dir: Path) -> tuple[Teacher, TrainConfig, dict[str, Any]]:
    """The teacher, config and saved state of a killed distillation in ``run_dir``; refused with a clear
    error if it is not a distillation that can go on: finished, from before resuming existed, or its
    teacher's file changed since (the student would learn another teacher's values)."""
    if not (run_dir / CHECKPOINT_NAME).is_file() and (run_dir / DISTILL_LOG).is_file():
        raise CheckpointError(f"cannot resume {run_dir}: it was killed before its first checkpoint "
                              "(distill.log_every steps); distil again")
    data = load_checkpoint(run_dir / CHECKPOINT_NAME)
    network_header(data)  # the student goes on learning from the frames it learned from
    state = data.get("train_state", {})
    if not state.get("distilled"):
        raise CheckpointError(f"cannot resume {run_dir} as a distillation: socialdqn distill did not write it")
    if "optimizer" not in data:
        raise CheckpointError(f"cannot resume {run_dir}: its checkpoint is from before distillations could "
                              "resume; distil again")
    if "actions" not in state:
        raise CheckpointError(f"cannot resume {run_dir}: its checkpoint records no actions to rebuild its labelled "
                              "states from (written before 2026-12-17's exact resume); distil again")
    if len(state["actions"]) != int(state["steps"]):
        raise CheckpointError(f"cannot resume {run_dir}: its checkpoint records {len(state['actions'])} actions "
                              f"for {state['steps']} steps")
    config = TrainConfig.from_dict(yaml.safe_load((run_dir / CONFIG_NAME).read_text()))
    averages = config.distill.ema is not None
    if averages != ("student" in data):
        raise CheckpointError(f"cannot resume {run_dir}: its config {'averages' if averages else 'does not average'}"
                              f" the student (distill.ema) but its checkpoint {'holds no' if averages else 'holds'}"
                              " student weights besides the average")
    if int(state["steps"]) >= config.distill.steps:
        raise CheckpointError(f"{run_dir} has finished ({state['steps']} of {config.distill.steps} steps)")
    recorded = config.raw.get("teacher") or state.get("teacher")
    if not isinstance(recorded, dict) or not {"checkpoint", "sha256"} <= recorded.keys():
        raise CheckpointError(f"cannot resume {run_dir}: neither its config nor its checkpoint records the teacher")
    teacher = load_teacher(recorded["checkpoint"])
    if teacher.record["sha256"] != recorded["sha256"]:
        raise CheckpointError(f"cannot resume {run_dir}: its teacher {recorded['checkpoint']} changed since "
                              f"(sha256 {teacher.record['sha256']}, recorded {recorded['sha256']})")
    return teacher, config, data


def state_digest(obs: Observation, teacher_frames: np.ndarray) -> str:
    """sha256 of one state in both pictures (the student's frames and emotion, the teacher's frames)."""
    digest = hashlib.sha256()
    for array in (obs["frames"], obs["emotion"], teacher_frames):
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def replay_actions(env: PairedEnv, states: LabelledStates, label: Callable[[Observation], np.ndarray], seed: int,
                   actions: list[int], progress: bool = False) -> tuple[Observation, np.ndarray, int]:
    """The env and the labelled states as ``actions`` from a reset with ``seed`` left them, labelling only the
    states the ring still holds; the last observation, its teacher Q-values and the episodes that ended."""
    from tqdm import tqdm

    first_kept = len(actions) + 1 - states.capacity  # states count from the reset's, number 0
    obs, _ = env.reset(seed=seed)
    episodes = 0
    replayed = tqdm(actions, disable=not progress or not actions, unit="step", desc="replay", dynamic_ncols=True)
    for number, action in enumerate(chain([None], replayed)):  # None: the reset's state
        if action is not None:
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                episodes += 1
                obs, _ = env.reset()
        if number >= first_kept:
            teacher_q = label(obs)
        else:
            states.skip()
    return obs, teacher_q, episodes


def distill(teacher: Teacher, config: TrainConfig, run_dir: Path, progress: bool = True,
            resume: dict[str, Any] | None = None) -> Path:
    """Teach the student for ``config.distill.steps`` steps, or the rest of them from ``resume`` (the
    checkpoint :func:`resume_distillation` read); returns the checkpoint's path."""
    from tqdm import tqdm

    seed_everything(config.seed)
    if resume is None:
        config.raw["git_commit"] = git_commit()
        atomic_write_text(run_dir / CONFIG_NAME, dump_yaml(config.raw))
    settings, num_emotions = config.distill, config.env.num_emotion_classes
    env = PairedEnv(config.env, teacher.config.env.camera_style, rewards=config.rewards)
    distiller = Distiller(teacher, config, config.torch_device())
    states = LabelledStates(settings.capacity, env.observation_space["frames"].shape, num_emotions, config.seed)
    rng = np.random.default_rng(config.seed)
    done, episodes, wall_before, resumed, actions = 0, 0, 0.0, [], []
    if resume is not None:
        saved = resume["train_state"]
        resumed = [*saved.get("resumed", []), {"steps": int(saved["steps"]), "git_commit": git_commit()}]
        distiller.load_weights(resume, int(saved.get("averaged", 0)))
        distiller.optimizer.load_state_dict(resume["optimizer"])
        distiller.updates, done, episodes = int(saved["updates"]), int(saved["steps"]), int(saved["episodes"])
        wall_before, actions = float(saved["wall_s"]), saved["actions"].tolist()
        rng.bit_generator.state, states.rng.bit_generator.state = saved["explore_rng"], saved["states_rng"]
        torch.set_rng_state(saved["torch_rng"])
        truncate_log(run_dir / DISTILL_LOG, DISTILL_FIELDS, "steps", done)
    started = time.perf_counter() - wall_before

    def label(obs: Observation) -> np.ndarray:
        q = distiller.teacher_q(env.second_frames(), obs["emotion"])
        states.add(obs["frames"], obs["emotion"], q)
        return q

    def save(steps: int, agreement: float | None, obs: Observation) -> None:
        weights = distiller.weights()
        save_checkpoint(run_dir / CHECKPOINT_NAME, model_state=weights.pop("model"),
                        meta=network_meta(config.social, num_emotions),
                        optimizer=distiller.optimizer.state_dict(), **weights,
                        train_state={"distilled": True, "steps": steps, "updates": distiller.updates,
                                     "episodes": episodes, "agreement": agreement,
                                     "wall_s": time.perf_counter() - started, "teacher": teacher.record,
                                     "explore_rng": rng.bit_generator.state,
                                     "states_rng": states.rng.bit_generator.state,
                                     "torch_rng": torch.get_rng_state(), "resumed": resumed,
                                     "averaged": distiller.averaged(),
                                     "actions": torch.tensor(actions, dtype=torch.uint8),
                                     "state_sha256": state_digest(obs, env.second_frames())},
                        config=config.raw)

    obs, teacher_q, replayed = replay_actions(env, states, label, config.seed, actions, progress)
    if resume is not None and (replayed, state_digest(obs, env.second_frames())) != (
            episodes, resume["train_state"]["state_sha256"]):
        raise CheckpointError(f"cannot resume {run_dir}: replaying its {done} recorded actions reached another "
                              "world than the killed run's (the simulator changed since?); distil again")
    losses: list[float] = []
    agreed: list[bool] = []
    with ExitStack() as stack:
        handle = stack.enter_context(open(run_dir / DISTILL_LOG, "w" if resume is None else "a", newline=""))
        writer = csv.DictWriter(handle, fieldnames=DISTILL_FIELDS)
        if resume is None:
            writer.writeheader()
        bar = stack.enter_context(tqdm(total=settings.steps, initial=done, disable=not progress, unit="step",
                                       desc="distill", dynamic_ncols=True))
        for step in range(done + 1, settings.steps + 1):
            student_q = distiller.student_q(obs["frames"], obs["emotion"])
            agreed.append(int(np.argmax(student_q)) == int(np.argmax(teacher_q)))
            action = explore(rng, settings.epsilon)
            actions.append(int(np.argmax(student_q)) if action is None else action)
            obs, _, terminated, truncated, _ = env.step(actions[-1])
            if terminated or truncated:
                episodes += 1
                obs, _ = env.reset()
            teacher_q = label(obs)
            if len(states) >= settings.min_size and step % settings.update_every == 0:
                losses.append(distiller.update(*states.sample(config.learner.batch_size)))
            bar.update(1)
            if step % settings.log_every == 0 or step == settings.steps:
                row: dict[str, Any] = {"steps": step, "updates": distiller.updates,
                                       "loss": round(float(np.mean(losses)), 6) if losses else "",
                                       "agreement": round(float(np.mean(agreed)), 4), "episodes": episodes,
                                       "states": len(states), "wall_s": round(time.perf_counter() - started, 2)}
                writer.writerow(row)
                handle.flush()
                bar.set_postfix(loss=row["loss"], agree=row["agreement"])
                save(step, row["agreement"], obs)
                losses.clear()
                agreed.clear()
    return run_dir / CHECKPOINT_NAME
