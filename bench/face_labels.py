"""Face labels as the robot's detector gives them: trained runs' greedy return under each labelling.

``env.face_labels: distance`` labels every face turned to the robot within 12 m; ``recall`` labels
a face as often as the robot's Haar detector finds one of its size and yaw (``docs/robot.md``), as
perception does on the robot. Each run given is evaluated greedily with the paper's protocol (its
runs x steps, evaluation seed 0) in its own camera style under both labellings (or those given),
with the random and emotion-only floors on request, and the table says which labelling it was
trained with. Results are printed, not written into the run folders (``socialdqn evaluate`` keeps
those).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from _common import machine
from socialdqn_agent.checkpoint import load_checkpoint, recorded_config, resolve_checkpoint
from socialdqn_agent.config import TrainConfig
from socialdqn_agent.evaluate import named_policy, run_protocol
from socialdqn_agent.face_labels import learned_from
from socialdqn_agent.runs import POLICIES
from socialdqn_common.emotions import FACE_LABELS


def evaluate(data: dict, config: TrainConfig, labels: str, seed: int, floors: bool) -> dict[str, dict]:
    """The loaded checkpoint's greedy policy (and the floors) under ``labels``, the paper's protocol."""
    env = replace(config.env, face_labels=labels)
    runs, steps, rewards = config.evaluation.runs, config.evaluation.steps, config.rewards
    results = {}
    for name in POLICIES if floors else ("greedy",):
        act, _ = named_policy(name, data, env, rewards, runs, steps, seed)
        results[name] = run_protocol(name, act, env, rewards, runs, steps, seed=seed, progress=False)
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="trained run folders")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed")
    parser.add_argument("--floors", action="store_true", help="also the random and emotion-only policies "
                        "(the same for every run of one world and labelling: give them once)")
    parser.add_argument("--labels", action="append", choices=FACE_LABELS,
                        help="evaluate under this labelling only (repeatable; default both)")
    parser.add_argument("--json", type=Path, help="write every result here as well")
    args = parser.parse_args()
    results = {}
    print(f"machine: {machine()}; evaluation seed {args.seed}\n")
    print("| run | trained with | evaluated with | greedy | " + ("random | emotion-only |" if args.floors else ""))
    print("|---|---|---|---|" + ("---|---|" if args.floors else ""))
    for run in args.runs:
        data = load_checkpoint(resolve_checkpoint(run), "cpu")
        config = TrainConfig.from_dict(recorded_config(data, run))
        simulator = learned_from(config.raw).simulator  # a fine-tuned run's env is its preset's, not its source's
        trained_with = simulator[0] if isinstance(simulator, tuple) else "bags only" if simulator is None else simulator
        for labels in args.labels or FACE_LABELS:
            result = evaluate(data, config, labels, args.seed, args.floors)
            results[f"{run}:{labels}"] = {name: {"mean_return": r["mean_return"], "std_return": r["std_return"]}
                                          for name, r in result.items()}
            cells = " | ".join(f"{r['mean_return']:+.2f} ± {r['std_return']:.2f}" for r in result.values())
            print(f"| {run} | {trained_with} | {labels} | {cells} |", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
