"""Replay memory at the paper's 50,000 transitions of 8x198x198 frames: resident memory, sampling rate,
and with ``--save-dir`` the time and size of saving it for a resume and of loading it back."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import psutil
from _common import fill_replay, machine
from socialdqn_agent.replay import ReplayBuffer, saved_files


def measure_save(buffer: ReplayBuffer, folder: Path, memmap_path: str) -> None:
    """Save (fsynced), load into a fresh buffer as a resumed run does, and check it draws the same batch."""
    path = folder / "replay-bench.npz"
    start = time.perf_counter()
    buffer.save(path)
    save_s = time.perf_counter() - start
    for file in saved_files(path):
        info = file.stat()
        print(f"saved {file.name}: {info.st_size / 2**30:.2f} GiB ({info.st_blocks * 512 / 2**30:.2f} GiB on disk)")
    print(f"save: {save_s:.1f} s")
    expected = buffer.sample(64)  # the restored buffer starts from the RNG state of the save
    capacity, storage = buffer.capacity, buffer.storage
    del buffer  # a resumed run starts a new process: its live map is created afresh
    restored = ReplayBuffer(capacity, storage=storage, memmap_path=memmap_path, seed=1)
    start = time.perf_counter()
    restored.load(path)
    load_s = time.perf_counter() - start
    same = bool((restored.sample(64).frames == expected.frames).all())
    print(f"load: {load_s:.1f} s ({restored.state_count():,} states); same batch drawn after load: {same}")
    for file in saved_files(path):
        file.unlink()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--transitions", type=int, default=50_000)
    parser.add_argument("--storage", default="lz4")
    parser.add_argument("--memmap-path", default="/tmp/socialdqn-bench-replay.u8")
    parser.add_argument("--save-dir", type=Path, help="also time save() and load() with files in this folder")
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
    states = buffer.state_count()
    reference_float = states * 8 * 198 * 198 * 4  # float32 tensors, s' object shared with the next s
    print(f"machine: {machine()}")
    print(f"storage {args.storage}: {len(buffer):,} transitions, {states:,} states stored")
    print(f"resident memory added: {resident / 2**30:.2f} GiB (frame store {buffer.frame_bytes() / 2**30:.2f} GiB; "
          f"uint8 without compression {states * 8 * 198 * 198 / 2**30:.1f} GiB; "
          f"reference float32 {reference_float / 2**30:.0f} GiB)")
    print(f"sampling: {1 / per_batch:,.0f} batches/s of 64 ({per_batch * 1e3:.1f} ms per batch, s and s')")
    print(f"fill rate incl. simulation: {args.transitions / fill_s:,.0f} transitions/s")
    if args.save_dir is not None:
        args.save_dir.mkdir(parents=True, exist_ok=True)
        measure_save(buffer, args.save_dir, args.memmap_path)


if __name__ == "__main__":
    main()
