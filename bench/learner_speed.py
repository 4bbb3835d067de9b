"""Learner throughput at batch 64 against the bare network compute it wraps."""

from __future__ import annotations

import argparse

import torch
from _common import fill_replay, machine, median_time
from socialdqn_agent.learner import DQNLearner, LearnerConfig
from socialdqn_agent.replay import ReplayBuffer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--transitions", type=int, default=3000)
    args = parser.parse_args()
    torch.manual_seed(0)
    buffer = ReplayBuffer(args.transitions, seed=0)
    fill_replay(buffer, args.transitions)
    learner = DQNLearner(LearnerConfig(batch_size=args.batch), device="cpu")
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


if __name__ == "__main__":
    main()
