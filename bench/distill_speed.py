"""Where a step of ``socialdqn distill`` goes: the paired render (the student's style and the teacher's),
the student's and the teacher's one-state forward passes, and the distillation update (batch 32, shifts),
which runs every ``distill.update_every`` steps. An untrained teacher: speed does not depend on weights."""

from __future__ import annotations

import argparse

import numpy as np
import torch
from _common import machine, median_time
from sim_human.paired import PairedEnv
from socialdqn_agent.config import build_config
from socialdqn_agent.distill import Distiller, LabelledStates, Teacher
from socialdqn_agent.network import build_network


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--steps", type=int, default=300, help="paired env steps timed (random actions)")
    args = parser.parse_args()
    torch.manual_seed(0)
    config = build_config("fast")  # the student's side: randomized style, shifts, batch 32
    distiller = Distiller(Teacher(build_network(True, 4).eval(), config, {}), config)
    env = PairedEnv(config.env, "flat", rewards=config.rewards)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)

    def step() -> None:
        nonlocal obs
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(0, 4)))
        if terminated or truncated:
            obs, _ = env.reset()

    states = LabelledStates(256, obs["frames"].shape, 4, seed=0)
    for _ in range(256):
        step()
        states.add(obs["frames"], obs["emotion"], distiller.teacher_q(env.second_frames(), obs["emotion"]))
    env_s = median_time(step, args.steps)
    student_s = median_time(lambda: distiller.student_q(obs["frames"], obs["emotion"]), args.repeats)
    teacher_s = median_time(lambda: distiller.teacher_q(env.second_frames(), obs["emotion"]), args.repeats)
    update_s = median_time(lambda: distiller.update(*states.sample(config.learner.batch_size)), args.repeats)
    print(f"machine: {machine()}; torch {torch.__version__}, {torch.get_num_threads()} threads")
    print(f"paired env step (randomized + flat, 8 frames each): {env_s * 1e3:.2f} ms")
    print(f"student forward, one state: {student_s * 1e3:.2f} ms; teacher forward: {teacher_s * 1e3:.2f} ms")
    print(f"distillation update, batch {config.learner.batch_size} with shifts: {update_s * 1e3:.0f} ms")
    kill, capacity = config.distill.steps - config.distill.log_every, config.distill.capacity
    print(f"a resume from step {kill:,} replays {kill:,} paired steps and labels the {capacity:,} states kept: "
          f"about {(kill * env_s + capacity * teacher_s):.0f} s (from the two figures above)")
    for every in (2, 4):
        per_step = env_s + student_s + teacher_s + update_s / every
        print(f"one update every {every} steps: {per_step * 1e3:.0f} ms a step, "
              f"{per_step * 10_000 / 60:.1f} min for 10,000 steps")


if __name__ == "__main__":
    main()
