"""Simulator throughput: env steps per second, each with its action, 8 rendered frames and labels."""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import machine
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.styles import STYLES
from socialdqn_common.camera import NAOQI_RESOLUTIONS

STRETCH = 100  # steps timed together in the paired comparison


def paired_rates(styles: tuple[str, ...], steps: int, passes: int, size: dict[str, int]) -> dict[str, float]:
    """CPU steps/s of each style on one action sequence (the world is the same in every style): each
    stretch of STRETCH steps is timed in every pass and its fastest pass kept, so other load on a
    shared machine slows passes rather than one style."""
    envs = {style: SocialEnv(SimConfig(camera_style=style, **size)) for style in styles}
    actions = np.random.default_rng(0).integers(0, 4, steps // STRETCH * STRETCH).reshape(-1, STRETCH)
    best = {style: np.full(len(actions), np.inf) for style in styles}
    for _ in range(passes):
        for style, env in envs.items():
            env.reset(seed=0)
            for index, stretch in enumerate(actions):
                start = time.process_time()
                for action in stretch:
                    _, _, terminated, truncated, _ = env.step(int(action))
                    if terminated or truncated:
                        env.reset()
                best[style][index] = min(best[style][index], time.process_time() - start)
    return {style: actions.size / times.sum() for style, times in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--style", choices=STYLES, default="flat", help="camera style (sim_human.styles)")
    parser.add_argument("--against", choices=STYLES, help="also compare with this style on the same actions")
    parser.add_argument("--passes", type=int, default=4, help="passes of the paired comparison")
    parser.add_argument("--resolution", choices=tuple(NAOQI_RESOLUTIONS), default="qvga",
                        help="camera mode rendered (the network's 198x198 state either way)")
    args = parser.parse_args()
    _, width, height = NAOQI_RESOLUTIONS[args.resolution]
    size = {"camera_width": width, "camera_height": height}
    env = SocialEnv(SimConfig(camera_style=args.style, **size))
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
    print(f"env steps/s (random policy, 8 frames of {width}x{height} rendered + resized per step): {rate:,.0f}")
    print(f"  = {1e3 / rate:.2f} ms per step; simulated time per step {sim_seconds / args.steps:.1f} s")
    print(f"  by this process's CPU time (less sensitive to other load): {args.steps / cpu:,.0f} steps/s")
    ticks = sim_seconds / env.config.tick_s / args.steps
    print(f"  {ticks:.0f} world ticks of {env.config.tick_s} s per step; "
          f"one {width}x{height} frame: {render_us:.1f} us")
    print(f"speed-up over SimDRLSR's ~11 s per step: {11.0 * rate:,.0f}x; "
          f"{sim_seconds / elapsed:,.0f}x faster than real time")
    if args.against:
        rates = paired_rates((args.style, args.against), min(args.steps, 2000), args.passes, size)
        ratio = rates[args.style] / rates[args.against]
        extra_us = (1 / rates[args.style] - 1 / rates[args.against]) * 1e6 / env.config.frames_per_state
        print(f"paired, same actions, fastest of {args.passes} passes per {STRETCH} steps, CPU time: "
              f"{args.style} {rates[args.style]:,.0f} steps/s, {args.against} {rates[args.against]:,.0f}: "
              f"ratio {ratio:.2f}, {extra_us:+.1f} us per frame")


if __name__ == "__main__":
    main()
