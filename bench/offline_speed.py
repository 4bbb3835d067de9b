"""Offline training speed from bags: reading and cross-checking transitions, then learner updates.

Needs recorded bags (e.g. from the README's graph): ``python bench/offline_speed.py --bags bags/*``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch
from _common import machine
from socialdqn_agent.config import build_config
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.offline import build_replay
from socialdqn_data.dataset import load_steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--bags", nargs="+", required=True)
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--preset", default="fast")
    args = parser.parse_args()
    torch.set_num_threads(2)
    config = build_config(args.preset)
    bags = [Path(b) for b in args.bags]
    size = sum(f.stat().st_size for b in bags for f in b.iterdir())
    start = time.perf_counter()
    steps, frames, report = load_steps(bags, config.env.num_emotion_classes, config.rewards, progress=False)
    loaded = time.perf_counter() - start
    replay, _ = build_replay(steps, frames, config.env.num_emotion_classes)
    built = time.perf_counter() - start - loaded
    learner = DQNLearner(config.learner, config.social, config.env.num_emotion_classes, "cpu")
    batch = config.learner.batch_size
    for _ in range(3):
        learner.update(replay.sample(batch))
    start = time.perf_counter()
    for _ in range(args.updates):
        learner.update(replay.sample(batch))
    per_update = (time.perf_counter() - start) / args.updates
    print(f"machine: {machine()}")
    print(f"read + cross-check {report.used} transitions ({len(frames)} frames, {size / 1e6:.0f} MB of bag) in "
          f"{loaded:.1f} s = {report.used / loaded:,.0f} transitions/s; replay built in {built:.1f} s")
    print(f"offline updates, batch {batch}: {per_update * 1e3:.0f} ms = {batch / per_update:,.0f} samples/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
