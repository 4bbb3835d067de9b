"""The DQN learner's fixes: target copied at start, BN synced, truncation bootstraps, update options."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from socialdqn_agent.learner import DQNLearner, LearnerConfig
from socialdqn_agent.replay import Batch


def batch(size: int = 4, terminated: float = 0.0, seed: int = 0) -> Batch:
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 256, (size, 8, 198, 198), dtype=np.uint8)
    emotion = np.eye(4, dtype=np.float32)[rng.integers(0, 4, size)]
    return Batch(frames, emotion, rng.integers(0, 4, size).astype(np.int64), np.ones(size, np.float32),
                 frames[::-1].copy(), emotion[::-1].copy(), np.full(size, terminated, np.float32))


def learner(**overrides) -> DQNLearner:
    torch.manual_seed(0)
    return DQNLearner(LearnerConfig(**overrides), device="cpu")


def test_target_starts_as_a_copy_of_the_online_network() -> None:
    agent = learner()
    for (name, online), target in zip(agent.online.state_dict().items(), agent.target.state_dict().values(),
                                      strict=True):
        assert torch.equal(online, target), name
    assert not agent.target.training


def test_soft_update_moves_weights_by_tau_and_copies_batchnorm_statistics() -> None:
    agent = learner(tau=0.25)
    before = {k: v.clone() for k, v in agent.target.state_dict().items()}
    agent.update(batch())
    online, target = agent.online.state_dict(), agent.target.state_dict()
    weight = "fc2.0.weight"
    torch.testing.assert_close(target[weight], before[weight] + 0.25 * (online[weight] - before[weight]))
    assert torch.equal(target["features.1.running_mean"], online["features.1.running_mean"])
    assert not torch.equal(target["features.1.running_mean"], before["features.1.running_mean"])


def test_hard_update_copies_every_n_learn_calls() -> None:
    agent = learner(target_update="hard", target_update_every=2)
    agent.update(batch())
    assert not torch.equal(agent.target.state_dict()["fc1.0.weight"], agent.online.state_dict()["fc1.0.weight"])
    agent.update(batch(seed=1))
    for key, value in agent.online.state_dict().items():
        assert torch.equal(agent.target.state_dict()[key], value), key


@pytest.mark.parametrize("double", [False, True])
def test_td_target_bootstraps_unless_terminated(double: bool) -> None:
    """Truncated transitions are stored with terminated=0, so they bootstrap; true terminals do not."""
    for terminated in (0.0, 1.0):
        agent = learner(gamma=0.5, double_dqn=double, lr=1e-12)
        data = batch(terminated=terminated)
        with torch.no_grad():
            next_frames = torch.from_numpy(data.next_frames)
            next_q = agent.target(next_frames, torch.from_numpy(data.next_emotion))
            if double:
                agent.online.eval()
                best = agent.online(next_frames, torch.from_numpy(data.next_emotion)).argmax(1, keepdim=True)
                agent.online.train()
                next_value = next_q.gather(1, best).squeeze(1)
            else:
                next_value = next_q.max(1).values
            agent.online.train()
            q = agent.online(torch.from_numpy(data.frames), torch.from_numpy(data.emotion))
            q = q.gather(1, torch.from_numpy(data.action)[:, None]).squeeze(1)
            expected = torch.mean((q - (1.0 + 0.5 * (1 - terminated) * next_value)) ** 2)
        stats = agent.update(data)
        assert stats["loss"] == pytest.approx(float(expected), rel=1e-4)


def test_huber_and_clipping_reduce_the_loss_on_a_fixed_batch() -> None:
    agent = learner(loss="huber", grad_clip=1.0, lr=1e-3)
    data = batch(size=8)
    losses = [agent.update(data)["loss"] for _ in range(15)]
    assert losses[-1] < losses[0]
    assert np.isfinite(losses).all()


def test_acting_uses_eval_mode_and_leaves_training_mode() -> None:
    agent = learner()
    frames = np.zeros((8, 198, 198), np.uint8)
    emotion = np.array([0, 1, 0, 0], np.float32)
    q1 = agent.q_values(frames, emotion)
    q2 = agent.q_values(frames, emotion)
    np.testing.assert_array_equal(q1, q2)  # eval mode: running statistics, no batch dependence
    assert agent.online.training
    action, q = agent.act(frames, emotion, 0.0, np.random.default_rng(0))
    assert action == int(np.argmax(q1))


def test_invalid_options_are_refused() -> None:
    for bad in ({"loss": "l1"}, {"optimizer": "sgd"}, {"target_update": "polyak"}, {"tau": 0.0}):
        with pytest.raises(ValueError):
            LearnerConfig(**bad)
