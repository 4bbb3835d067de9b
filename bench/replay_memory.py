"""Replay memory at the paper's 50,000 transitions of 8x198x198 frames: resident memory and sampling rate."""

from __future__ import annotations

import argparse
import time

import psutil
from _common import fill_replay, machine
from socialdqn_agent.replay import ReplayBuffer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--transitions", type=int, default=50_000)
    parser.add_argument("--storage", default="lz4")
    parser.add_argument("--memmap-path", default="/tmp/socialdqn-bench-replay.u8")
    args = parser.parse_args()
    process = psutil.Process()
    baseline = process.memory_info().rss
    buffer = ReplayBuffer(args.transitions, storage=args.storage, memmap_path=args.memmap_path, seed=0)
    start = time.perf_counter()
    fill_replay(buffer, args.transitions)
    fill_s = time.perf_counter() - start
    resident = process.memory_info().rss - baseline
    start = time.perf_counter()
    batches = 200
    for _ in range(batches):
        buffer.sample(64)
    per_batch = (time.perf_counter() - start) / batches
    states = buffer.state_serial + 1
    reference_float = states * 8 * 198 * 198 * 4  # float32 tensors, s' object shared with the next s
    print(f"machine: {machine()}")
    print(f"storage {args.storage}: {len(buffer):,} transitions, {states:,} states stored")
    print(f"resident memory added: {resident / 2**30:.2f} GiB (frame store {buffer.frame_bytes() / 2**30:.2f} GiB; "
          f"uint8 without compression {states * 8 * 198 * 198 / 2**30:.1f} GiB; "
          f"reference float32 {reference_float / 2**30:.0f} GiB)")
    print(f"sampling: {1 / per_batch:,.0f} batches/s of 64 ({per_batch * 1e3:.1f} ms per batch, s and s')")
    print(f"fill rate incl. simulation: {args.transitions / fill_s:,.0f} transitions/s")


if __name__ == "__main__":
    main()
