"""Simulator throughput: env steps per second, each with its action, 8 rendered frames and labels."""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import machine
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.styles import STYLES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--style", choices=STYLES, default="flat", help="camera style (sim_human.styles)")
    args = parser.parse_args()
    env = SocialEnv(SimConfig(camera_style=args.style))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    sim_seconds = 0.0
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(args.steps):
        before = env.now
        _, _, terminated, truncated, _ = env.step(int(rng.integers(4)))
        sim_seconds += env.now - before
        if terminated or truncated:
            env.reset()
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    start = time.perf_counter()
    for _ in range(2000):
        env.render_frame()
    render_us = (time.perf_counter() - start) / 2000 * 1e6
    rate = args.steps / elapsed
    print(f"machine: {machine()}; camera style: {args.style}")
    print(f"env steps/s (random policy, 8 frames of 320x240 rendered + resized per step): {rate:,.0f}")
    print(f"  = {1e3 / rate:.2f} ms per step; simulated time per step {sim_seconds / args.steps:.1f} s")
    print(f"  by this process's CPU time (less sensitive to other load): {args.steps / cpu:,.0f} steps/s")
    ticks = sim_seconds / env.config.tick_s / args.steps
    print(f"  {ticks:.0f} world ticks of {env.config.tick_s} s per step; one 320x240 frame: {render_us:.1f} us")
    print(f"speed-up over SimDRLSR's ~11 s per step: {11.0 * rate:,.0f}x; "
          f"{sim_seconds / elapsed:,.0f}x faster than real time")


if __name__ == "__main__":
    main()
