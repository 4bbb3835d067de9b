"""Scenarios for the referee study, picked from recorded bags (``socialdqn referee export``).

A scenario is one recorded state (its 8 camera frames and their majority emotion) and the action
the robot took in it. Only transitions that pass the offline loader's cross-checks are used, so a
referee never judges a state the robot did not really see. Selection is stratified over (action,
emotion) cells, so every action and every emotion group is represented even when the robot
mostly did one thing. Other policies (``--policies``) and a seeded random policy are asked for
their action on the same states, so all policies are judged on the same scenarios.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import tempfile
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from socialdqn_agent.checkpoint import load_network, resolve_checkpoint
from socialdqn_agent.config import build_config
from socialdqn_agent.policy import EpsilonSchedule, Policy
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES, one_hot
from socialdqn_common.state import FRAME_SIZE, to_network_frame
from socialdqn_data.dataset import Step, load_steps

from socialdqn_referee.errors import RefereeError
from socialdqn_referee.study import STUDY_FORMAT, now_utc

NUM_EMOTIONS = 4  # the paper's grouping: no_face, neutral, positive, negative
RECORDED, RANDOM = "recorded", "random"


class ExportError(RefereeError):
    """Bags, policies or an output folder the export cannot use, with the reason."""


def stratified(steps: list[Step], n: int, rng: random.Random) -> list[Step]:
    """Up to ``n`` steps, taken round-robin from the (action, emotion) cells in a seeded order."""
    cells: dict[tuple[int, int], list[Step]] = defaultdict(list)
    for step in steps:
        cells[(step.action, step.state_emotion)].append(step)
    queues = []
    for key in sorted(cells):
        members = list(cells[key])
        rng.shuffle(members)
        queues.append(members)
    picked: list[Step] = []
    while len(picked) < n and any(queues):
        for queue in queues:
            if queue and len(picked) < n:
                picked.append(queue.pop())
    return picked


def policy_names(runs: list[Path], taken: list[str] | tuple[str, ...] = ()) -> list[str]:
    """A name for each run: its folder's, numbered where another run or a name already ``taken`` has it."""
    names: list[str] = []
    for run in runs:
        base = Path(run).resolve().name if Path(run).is_dir() else Path(run).resolve().parent.name
        name, k = base, 2
        while name in names or name in (RECORDED, RANDOM, *taken):
            name, k = f"{base}-{k}", k + 1
        names.append(name)
    return names


def checkpoint_path(run: Path | str) -> str:
    """The checkpoint a policy was read from, as recorded in the manifest: the file itself, so a
    ``runs/latest`` given on the command line still names what was judged after it moves on."""
    return str(resolve_checkpoint(run).resolve())


def greedy_actions(run: Path, inputs: list[tuple[np.ndarray, np.ndarray]]) -> list[str]:
    """The run's greedy action on each (network frames, emotion one-hot) input."""
    network, _ = load_network(resolve_checkpoint(run), expect_emotions=NUM_EMOTIONS)
    policy = Policy(network, EpsilonSchedule())
    return [ACTIONS[int(np.argmax(policy.q_values(frames, emotion)))] for frames, emotion in inputs]


def export_study(bags: list[Path], out: Path, n: int = 100, seed: int = 0, runs: list[Path] | None = None,
                 progress: bool = True) -> dict[str, Any]:
    """Write the study folder ``out`` (manifest.json and frames/); returns the manifest.

    The folder is assembled beside ``out`` and renamed into place at the end, so an interrupted
    export leaves nothing half-written, and an existing study is never overwritten.
    """
    out = Path(out)
    if out.exists():
        raise ExportError(f"{out} exists; choose a new study folder (answers are never overwritten)")
    if n < 1:
        raise ExportError(f"--n must be at least 1, not {n}")
    runs = [Path(r) for r in runs or []]
    config = build_config("paper")
    steps, frames, report = load_steps([Path(b) for b in bags], NUM_EMOTIONS, config.rewards, frame_size=None,
                                       progress=progress)
    if not steps:
        raise ExportError(f"no usable transitions in {', '.join(map(str, bags))} ({report.summary()})")
    rng = random.Random(seed)
    picked = stratified(steps, n, rng)
    rng.shuffle(picked)  # scenario ids carry no hint of action or emotion
    states = [([frames[s] for s in step.state], step.state_emotion) for step in picked]
    names = policy_names(runs)
    choices: dict[str, list[str]] = {RECORDED: [ACTIONS[step.action] for step in picked]}
    random_rng = random.Random(f"{seed}-random")
    choices[RANDOM] = [random_rng.choice(ACTIONS) for _ in picked]
    if runs:  # the network's view of each state, computed once for every policy
        inputs = [(np.stack([to_network_frame(frame, FRAME_SIZE) for frame in gray_frames]),
                   one_hot(emotion, NUM_EMOTIONS)) for gray_frames, emotion in states]
        for name, run in zip(names, runs, strict=True):
            choices[name] = greedy_actions(run, inputs)

    classes = CLASS_NAMES[NUM_EMOTIONS]
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        scenarios = []
        for index, (step, (gray_frames, emotion)) in enumerate(zip(picked, states, strict=True), start=1):
            scenario_id = f"s{index:03d}"
            folder = staging / "frames" / scenario_id
            folder.mkdir(parents=True)
            paths = []
            for k, frame in enumerate(gray_frames):
                if not cv2.imwrite(str(folder / f"{k}.png"), frame):
                    raise ExportError(f"could not write {folder / f'{k}.png'}")
                paths.append(f"frames/{scenario_id}/{k}.png")
            scenarios.append({
                "id": scenario_id, "emotion": classes[emotion], "action": ACTIONS[step.action],
                "policies": {name: choices[name][index - 1] for name in choices},
                "frames": paths, "bag": step.bag, "run": step.run, "episode": step.episode, "step": step.step,
                "stamps_ns": list(step.state),
            })
        manifest = {
            "format": STUDY_FORMAT, "name": out.name,
            "created": now_utc(), "seed": seed,
            "actions": list(ACTIONS), "emotion_classes": list(classes), "policies": list(choices),
            "policy_runs": {name: checkpoint_path(run) for name, run in zip(names, runs, strict=True)},
            "bags": [str(b) for b in bags], "transitions_available": len(steps), "scenarios": scenarios,
        }
        (staging / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
        (staging / "answers").mkdir()
        os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return manifest


def cell_counts(manifest: dict[str, Any]) -> str:
    """A small action × emotion table of the exported scenarios, for the terminal."""
    classes = manifest["emotion_classes"]
    counts = {(a, e): 0 for a in ACTIONS for e in classes}
    for scenario in manifest["scenarios"]:
        counts[(scenario["action"], scenario["emotion"])] += 1
    lines = [f"{'':<10}" + "".join(f"{e:>10}" for e in classes)]
    lines += [f"{a:<10}" + "".join(f"{counts[(a, e)]:>10}" for e in classes) for a in ACTIONS]
    return "\n".join(lines)
