"""What the simulated world's open choices do: the random and a scripted ground-truth policy under
the paper's protocol, where the human's table draws happen, how far a visible person stands, and how
many states show no face, for the default world and for each ``--vary FIELD=V1,V2`` of SimConfig.

The scripted policy reads the simulator's state, not the frames: handshake when the human is close
(<= 2 m) and faces the robot, wave in the middle band (<= 6 m) when facing, look when facing
farther away, otherwise wait. It is a yardstick for what the world allows, not a learned result.

    python bench/world_stats.py --runs 20 --vary walk_speed_mps=1.0,1.4 --vary offer_window_s=0.5:2.0
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np
from _common import machine
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.human import SimHuman
from socialdqn_agent.evaluate import EVAL_SEED_OFFSET
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import NO_FACE
from tqdm import tqdm

BANDS = ("close", "middle", "far")


def scripted_action(env: SocialEnv) -> int:
    human, robot = env.human, env.robot
    if not human.faces(robot):
        return ACTIONS.index("wait")
    band = human.distance_band(robot)
    return ACTIONS.index({"close": "handshake", "middle": "wave", "far": "look"}[band])


def measure(config: SimConfig, policy: str, runs: int, steps: int, seed: int) -> dict:
    """The protocol's returns (time-out penalty left out, as evaluate does) and the world's statistics."""
    env = SocialEnv(config)
    draws: Counter[str] = Counter()
    original = SimHuman._draw

    def counting_draw(human: SimHuman, perceived, robot):
        if perceived is not None:  # "no action" never reaches the tables
            draws[human.distance_band(robot)] += 1
        return original(human, perceived, robot)

    SimHuman._draw = counting_draw
    rng = np.random.default_rng(seed)
    returns, visible, no_face_states, states = [], Counter(), 0, 0
    try:
        for run in range(runs):
            env.reset(seed=seed + EVAL_SEED_OFFSET + run)
            total = 0.0
            for _ in range(steps):
                action = int(rng.integers(len(ACTIONS))) if policy == "random" else scripted_action(env)
                _, _, terminated, truncated, info = env.step(action)
                total += info["action_reward"]
                states += 1
                no_face_states += all(label == NO_FACE for label in env.frame_labels)
                robot, human = env.robot, env.human
                if env.camera.in_view(robot.head_yaw, robot.xy, robot.yaw, human.xy):
                    visible[human.distance_band(robot)] += 1
                if terminated or truncated:
                    env.reset()
            returns.append(total)
    finally:
        SimHuman._draw = original
    shares = lambda counts: {b: counts[b] / max(1, sum(counts.values())) for b in BANDS}  # noqa: E731
    return {"mean_return": float(np.mean(returns)), "sem": float(np.std(returns, ddof=1) / np.sqrt(runs)),
            "draw_bands": shares(draws), "visible_bands": shares(visible), "no_face_states": no_face_states / states}


def parse_value(text: str):
    if ":" in text:
        return [float(v) for v in text.split(":")]
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs of --steps consecutive steps per policy")
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vary", action="append", default=[], metavar="FIELD=V1,V2",
                        help="a SimConfig field and values (a:b for a pair such as offer_window_s)")
    parser.add_argument("--json", type=Path, help="write the results here too")
    args = parser.parse_args()
    variants = [("default", {})]
    for item in args.vary:
        field, _, values = item.partition("=")
        variants += [(f"{field}={value}", {field: parse_value(value)}) for value in values.split(",")]
    results = {}
    for name, change in tqdm(variants, unit="world"):
        config = SimConfig(**change)
        results[name] = {policy: measure(config, policy, args.runs, args.steps, args.seed)
                         for policy in ("random", "scripted")}
    print(f"machine: {machine()}; {args.runs} runs x {args.steps} steps per policy, seed {args.seed}")
    print("| world | random | scripted | draws close / middle / far (random) | visible person close / middle / "
          "far (random) | no-face states (random, scripted) |")
    print("|---|---|---|---|---|---|")
    for name, by_policy in results.items():
        rnd, scr = by_policy["random"], by_policy["scripted"]
        bands = lambda shares: " / ".join(f"{shares[b]:.0%}" for b in BANDS)  # noqa: E731
        print(f"| {name} | {rnd['mean_return']:+.2f} ± {rnd['sem']:.2f} | {scr['mean_return']:+.2f} ± "
              f"{scr['sem']:.2f} | {bands(rnd['draw_bands'])} | {bands(rnd['visible_bands'])} | "
              f"{rnd['no_face_states']:.0%}, {scr['no_face_states']:.0%} |")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
