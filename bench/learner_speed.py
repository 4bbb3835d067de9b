"""Learner throughput at batch 64 against the bare network compute it wraps; ``--augment shift``
adds the cost of DrQ's random shift per update, ``--precision bf16`` the bf16-autocast update and
``--compile`` the update with both networks under ``torch.compile`` (not used in training: it measured
slower on this CPU), each timed alternately with the plain fp32 update so that load changes hit both alike."""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from _common import fill_replay, machine, median_time
from socialdqn_agent.config import learner_config
from socialdqn_agent.learner import AUGMENTS, PRECISIONS, DQNLearner, random_shifts, shift_frames
from socialdqn_agent.replay import ReplayBuffer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--transitions", type=int, default=3000)
    parser.add_argument("--augment", choices=AUGMENTS, default="none",
                        help="shift: also time updates with learner.augment=shift (the default augment_pad)")
    parser.add_argument("--precision", choices=PRECISIONS, default="fp32",
                        help="bf16: also time updates with learner.precision=bf16")
    parser.add_argument("--compile", action="store_true",
                        help="also time updates with the online and target networks compiled (inductor)")
    args = parser.parse_args()
    torch.manual_seed(0)
    buffer = ReplayBuffer(args.transitions, seed=0)
    fill_replay(buffer, args.transitions)
    learner = DQNLearner(learner_config(batch_size=args.batch), device="cpu")
    batch = buffer.sample(args.batch)
    frames = torch.from_numpy(batch.frames).contiguous(memory_format=torch.channels_last)
    emotion = torch.from_numpy(batch.emotion)
    actions = torch.from_numpy(batch.action)

    def bare_forward_backward() -> None:
        q = learner.online(frames, emotion).gather(1, actions[:, None])
        learner.optimizer.zero_grad()
        q.mean().backward()
        learner.optimizer.step()

    def bare_dqn_compute() -> None:
        with torch.no_grad():
            learner.target(frames, emotion)
        bare_forward_backward()

    sample_s = median_time(lambda: buffer.sample(args.batch), args.repeats)
    fwd_bwd_s = median_time(bare_forward_backward, args.repeats)
    dqn_s = median_time(bare_dqn_compute, args.repeats)
    update_s = median_time(lambda: learner.update(buffer.sample(args.batch)), args.repeats)
    act_s = median_time(lambda: learner.q_values(batch.frames[0], batch.emotion[0]), 200)
    print(f"machine: {machine()}; torch {torch.__version__}, {torch.get_num_threads()} threads")
    print(f"batch {args.batch}: full learner update (sample + TD target + fwd/bwd + Adam + target update): "
          f"{update_s * 1e3:.0f} ms = {args.batch / update_s:,.0f} samples/s")
    print(f"  bare online forward+backward+Adam: {fwd_bwd_s * 1e3:.0f} ms -> ratio {update_s / fwd_bwd_s:.2f}x")
    print(f"  bare DQN compute (target forward + the above): {dqn_s * 1e3:.0f} ms -> ratio {update_s / dqn_s:.2f}x")
    print(f"  replay sampling alone: {sample_s * 1e3:.1f} ms ({sample_s / update_s:.1%} of an update)")
    print(f"acting (one state, eval mode): {act_s * 1e3:.2f} ms")
    if args.augment == "shift":
        augment_cost(learner, buffer, args.batch, args.repeats)
    if args.precision == "bf16":
        bf16 = DQNLearner(learner_config(batch_size=args.batch, precision="bf16"), device="cpu")
        times = alternate_updates({"fp32": learner, "bf16": bf16}, buffer, args.batch, args.repeats)
        print(f"batch {args.batch}, precision bf16: update {times['bf16'] * 1e3:.0f} ms vs "
              f"{times['fp32'] * 1e3:.0f} ms in fp32 ({times['fp32'] / times['bf16']:.2f}x)")
    if args.compile:
        compile_cost(learner, buffer, args.batch, args.repeats)


def compile_cost(eager: DQNLearner, buffer: ReplayBuffer, batch_size: int, repeats: int) -> None:
    """The update with ``nn.Module.compile()`` on both networks (state_dict keys unchanged), in fp32 and bf16."""
    learners = {"fp32": eager}
    for precision in PRECISIONS:
        compiled = DQNLearner(learner_config(batch_size=batch_size, precision=precision), device="cpu")
        start = time.perf_counter()
        compiled.online.compile()
        compiled.target.compile()
        for _ in range(3):  # the first calls compile
            compiled.update(buffer.sample(batch_size))
        print(f"torch.compile, {precision}: compiling and 3 first updates {time.perf_counter() - start:.0f} s")
        learners[f"{precision}+compile"] = compiled
    learners["bf16"] = DQNLearner(learner_config(batch_size=batch_size, precision="bf16"), device="cpu")
    times = alternate_updates(learners, buffer, batch_size, repeats)
    print(f"batch {batch_size}, update: " + ", ".join(f"{name} {t * 1e3:.0f} ms" for name, t in times.items()))


def alternate_updates(learners: dict[str, DQNLearner], buffer: ReplayBuffer, batch_size: int,
                      repeats: int) -> dict[str, float]:
    """Median update time of each learner, one update of each per repeat, after two warm-up rounds."""
    times: dict[str, list[float]] = {name: [] for name in learners}
    for repeat in range(repeats + 2):
        for name, learner in learners.items():
            batch = buffer.sample(batch_size)
            start = time.perf_counter()
            learner.update(batch)
            if repeat >= 2:
                times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def augment_cost(plain: DQNLearner, buffer: ReplayBuffer, batch_size: int, repeats: int) -> None:
    """Plain and shifted updates alternate (one of each per repeat) so load changes hit both alike."""
    config = learner_config(batch_size=batch_size, augment="shift")
    augmented = DQNLearner(config, device="cpu")
    times = alternate_updates({"none": plain, "shift": augmented}, buffer, batch_size, repeats)
    none_s, shift_s = times["none"], times["shift"]
    frames = buffer.sample(batch_size).frames
    convert_s = median_time(lambda: plain._frames_tensor(frames), repeats)
    pad = config.augment_pad
    moved_s = median_time(lambda: shift_frames(torch.from_numpy(frames), random_shifts(batch_size, pad)), repeats)
    print(f"batch {batch_size}, augment shift (pad {pad}): update {shift_s * 1e3:.0f} ms vs "
          f"{none_s * 1e3:.0f} ms without (+{shift_s / none_s - 1:.1%}); one state batch: shift "
          f"{moved_s * 1e3:.1f} ms vs plain channels_last conversion {convert_s * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
