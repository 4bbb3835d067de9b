"""Decisions across renderers: does a policy shown one camera style choose what a reference policy
chooses on another style's picture of the same state?

Returns say how well a policy does; they do not say whether it decides for the reasons a clear view
gives. Here the run acts greedily in the evaluated style, on the evaluation protocol's episodes (its
seeds, its steps, the run's own actions driving the world), and every state is also rendered in the
reference's training style (:class:`sim_human.paired.PairedEnv`), where the reference, by default the
teacher a distilled run records, chooses too. The share of states where the two choose the same
action is set beside that of the emotion-only floor (the best fixed action per emotion) with the
same reference: a policy whose pictures carry what the reference reads agrees more than the floor.
A flat teacher judged against itself in another style measures how much of its own decision survives
the change of pictures.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from sim_human.config import DR_BOUNDS
from sim_human.paired import PairedEnv
from sim_human.styles import RANDOMIZED
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES

from socialdqn_agent.checkpoint import CheckpointError
from socialdqn_agent.distill import Teacher, load_teacher
from socialdqn_agent.evaluate import EvaluationTarget, greedy_policy, named_policy, run_protocol, torch_threads
from socialdqn_agent.presets import ConfigError


def recorded_teacher(target: EvaluationTarget) -> dict[str, Any] | None:
    """The teacher a distilled run records (its checkpoint and sha256), or None for a run that was not distilled."""
    recorded = target.config.raw.get("teacher")
    return recorded if isinstance(recorded, dict) and {"checkpoint", "sha256"} <= recorded.keys() else None


def reference_of(target: EvaluationTarget, reference: str | Path | None = None) -> Teacher:
    """The reference policy: ``reference`` (a run folder or checkpoint) or the teacher the run records, refused if
    that file changed since; and refused unless its world is the run's, since the two must see one state."""
    if reference is None:
        recorded = recorded_teacher(target)
        if recorded is None:
            raise ConfigError("the run records no teacher (it was not distilled): name a reference with --reference")
        teacher = load_teacher(recorded["checkpoint"], target.device, option="its teacher")
        if teacher.record["sha256"] != recorded["sha256"]:
            raise CheckpointError(f"the run's teacher {recorded['checkpoint']} changed since it was distilled "
                                  f"(sha256 {teacher.record['sha256']}, recorded {recorded['sha256']})")
    else:
        teacher = load_teacher(reference, target.device, option="--reference")
    differing = _world_differences(teacher, target)
    if differing:
        raise ConfigError(f"the reference {teacher.record['checkpoint']} was trained in another world than the run "
                          f"(env.{', env.'.join(differing)} differ): the two would not see one state")
    return teacher


def _world_differences(reference: Teacher, target: EvaluationTarget) -> list[str]:
    """The env settings that change the states or the reference's picture of them: all but the camera style,
    and the randomized style's ranges only where the reference sees that style (they draw no other picture)."""
    ignored = {"camera_style", *(() if reference.config.env.camera_style == RANDOMIZED else DR_BOUNDS)}
    return [field.name for field in fields(target.env) if field.name not in ignored
            and getattr(target.env, field.name) != getattr(reference.config.env, field.name)]


def decision_agreement(target: EvaluationTarget, reference: Teacher, runs: int | None = None,
                       steps: int | None = None, seed: int = 0, threads: int = 1,
                       progress: bool = True) -> dict[str, Any]:
    """How often the run (greedy, in ``target.env``'s style) and the emotion-only floor choose the reference's
    greedy action on the reference's picture of the same state, overall and per observed emotion class, with
    the counts of every (reference, run) pair of actions and the run's return on those episodes."""
    config = target.config
    runs, steps = runs or config.evaluation.runs, steps or config.evaluation.steps
    classes = CLASS_NAMES[target.env.num_emotion_classes]
    pairs = np.zeros((len(classes), len(ACTIONS), len(ACTIONS)), np.int64)  # [emotion, reference, run]
    floor_agrees = np.zeros(len(classes), np.int64)
    with torch_threads(threads):
        def policy(name: str):  # as socialdqn evaluate builds it
            return named_policy(name, target.checkpoint, target.env, config.rewards, runs, steps, seed, target.device)

        (act, _), (floor, floor_record) = policy("greedy"), policy("emotion-only")
        reference_act = greedy_policy(reference.network, target.device)
        env = PairedEnv(target.env, reference.config.env.camera_style, rewards=config.rewards)

        def act_and_compare(obs: dict[str, np.ndarray]) -> int:
            action, observed = act(obs), int(np.argmax(obs["emotion"]))
            chosen = reference_act({"frames": env.second_frames(), "emotion": obs["emotion"]})
            pairs[observed, chosen, action] += 1
            floor_agrees[observed] += floor(obs) == chosen
            return action

        played = run_protocol("agreement", act_and_compare, target.env, config.rewards, runs, steps, seed=seed,
                              progress=progress, env=env)

    def shares(matrix: np.ndarray, floor_count: int) -> dict[str, Any]:
        states = int(matrix.sum())
        return {"states": states,
                "agreement": round(float(np.trace(matrix)) / states, 4) if states else None,
                "emotion_only_agreement": round(floor_count / states, 4) if states else None}

    return {"style": target.env.camera_style, "reference": reference.record,
            "reference_style": reference.config.env.camera_style, "runs": runs, "steps_per_run": steps,
            "seed": seed, "mean_return": played["mean_return"], **shares(pairs.sum(axis=0), int(floor_agrees.sum())),
            "by_emotion": {name: shares(pairs[i], int(floor_agrees[i])) for i, name in enumerate(classes)},
            "pairs": {"rows": "reference's action", "columns": "run's action", "actions": list(ACTIONS),
                      "counts": pairs.sum(axis=0).tolist()},
            "emotion_actions": floor_record["emotion_actions"]}
