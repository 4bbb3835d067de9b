"""The DQN learner's fixes: target copied at start, BN synced, truncation bootstraps, update options."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from socialdqn_agent.config import learner_config
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.replay import Batch, ReplayBuffer


def batch(size: int = 4, seed: int = 0) -> Batch:
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 256, (size, 8, 198, 198), dtype=np.uint8)
    emotion = np.eye(4, dtype=np.float32)[rng.integers(0, 4, size)]
    return Batch(frames, emotion, rng.integers(0, 4, size).astype(np.int64), np.ones(size, np.float32),
                 frames[::-1].copy(), emotion[::-1].copy(), np.zeros(size, np.float32))


def learner(**overrides) -> DQNLearner:
    torch.manual_seed(0)
    return DQNLearner(learner_config(**overrides), device="cpu")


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


# --- TD targets from networks with hand-set weights ------------------------------------------------
#
# Both networks ignore the image (fc1 is zero) and give Q(e, a) = m[a] * v[e] + c[a] for the state's
# emotion class e, with v = (0, 1, 2, 3) for (no_face, neutral, positive, negative):
#
#   online  m = (1, -1, 0, 0.25), c = (0, 3, 1, 0)    target  m = (0, 1, -1, 2), c = (1, 2, 4, 0)
#     no_face   0  3  1  0     argmax look              1  2  4  0     max 4
#     neutral   1  2  1  0.25  argmax look              1  3  3  2     max 3
#     positive  2  1  1  0.5   argmax wait              1  4  2  4     max 4
#     negative  3  0  1  0.75  argmax wait              1  5  1  6     max 6
#
# With gamma = 0.5, the three transitions pushed through the replay buffer (ACTIONS: wait, look, wave,
# handshake) have these TD errors q - target, by hand:
#   ordinary   neutral, wave, r = -0.1 -> positive: q = 1;   DQN -0.1 + 0.5 * 4 = 1.9 (error -0.9);
#              Double DQN: online argmax wait, target Q 1: -0.1 + 0.5 * 1 = 0.4 (error 0.6)
#   truncated  positive, look, r = 0 + ep_fail = -1 -> negative: q = 1 (bootstraps: a time-out is no terminal);
#              DQN -1 + 0.5 * 6 = 2 (error -1); Double DQN -1 + 0.5 * 1 = -0.5 (error 1.5)
#   terminated positive, handshake, r = 1 -> no_face: q = 0.5; target 1 (error -0.5); bootstrapping
#              it would give 3 (DQN) or 2 (Double DQN)
EMOTION_SCALE = (0.0, 1.0, 2.0, 3.0)
ONLINE_Q = ((1.0, -1.0, 0.0, 0.25), (0.0, 3.0, 1.0, 0.0))
TARGET_Q = ((0.0, 1.0, -1.0, 2.0), (1.0, 2.0, 4.0, 0.0))
NEUTRAL, POSITIVE, NEGATIVE, NO_FACE = 1, 2, 3, 0
WAIT, LOOK, WAVE, HANDSHAKE = range(4)
TD_ERRORS = {  # (kind, double) -> q - target
    ("ordinary", False): -0.9, ("ordinary", True): 0.6,
    ("truncated", False): -1.0, ("truncated", True): 1.5,
    ("terminated", False): -0.5, ("terminated", True): -0.5,
}
KIND_OF_REWARD = {-0.1: "ordinary", -1.0: "truncated", 1.0: "terminated"}


def set_q(network: torch.nn.Module, slopes: tuple[float, ...], offsets: tuple[float, ...]) -> None:
    """Weights that make Q(e, a) = slopes[a] * EMOTION_SCALE[e] + offsets[a], whatever the frames."""
    with torch.no_grad():
        for parameter in network.parameters():
            parameter.zero_()
        for e, scale in enumerate(EMOTION_SCALE):
            network.linear[0].weight[e, e] = 1.0  # social stream unit e = the one-hot's entry e
            network.fc2[0].weight[0, 256 + e] = scale  # fc2 unit 0 = v[e]; the image half (fc1) is all zero
        network.classifier[0].weight[:, 0] = torch.tensor(slopes)
        network.classifier[0].bias[:] = torch.tensor(offsets)


def known_q_learner(**overrides) -> DQNLearner:
    agent = DQNLearner(learner_config(gamma=0.5, lr=1e-12, **overrides), device="cpu")
    set_q(agent.online, *ONLINE_Q)
    set_q(agent.target, *TARGET_Q)
    return agent


def one_hot(e: int) -> np.ndarray:
    return np.eye(4, dtype=np.float32)[e]


@pytest.fixture(scope="module")
def replayed() -> dict[str, Batch]:
    """One batch per kind of transition, as the replay buffer hands them out."""
    rng = np.random.default_rng(0)

    def frames() -> np.ndarray:
        return rng.integers(0, 256, (8, 198, 198), dtype=np.uint8)

    replay = ReplayBuffer(16, storage="ram", seed=1)
    replay.start_episode(frames(), one_hot(NEUTRAL))
    replay.add(WAVE, -0.1, frames(), one_hot(POSITIVE), terminated=False, truncated=False)
    replay.add(LOOK, 0.0 - 1.0, frames(), one_hot(NEGATIVE), terminated=False, truncated=True)
    replay.start_episode(frames(), one_hot(POSITIVE))
    replay.add(HANDSHAKE, 1.0, frames(), one_hot(NO_FACE), terminated=True, truncated=False)
    batch = replay.sample(48)
    kinds = np.array([KIND_OF_REWARD[round(float(r), 6)] for r in batch.reward])
    split = {}
    for kind in KIND_OF_REWARD.values():
        rows = kinds == kind
        assert rows.any(), f"no {kind} transition sampled"
        split[kind] = Batch(*(getattr(batch, name)[rows] for name in Batch.__dataclass_fields__))
    return split


@pytest.mark.parametrize("double", [False, True], ids=["dqn", "double-dqn"])
@pytest.mark.parametrize("kind", ["ordinary", "truncated", "terminated"])
def test_td_targets_from_the_replay_match_hand_computed_values(replayed: dict[str, Batch], kind: str,
                                                               double: bool) -> None:
    """Truncated transitions bootstrap from the target network; only true terminals do not."""
    error = TD_ERRORS[(kind, double)]
    stats = known_q_learner(double_dqn=double).update(replayed[kind])
    assert stats["loss"] == pytest.approx(error ** 2, rel=1e-5)


@pytest.mark.parametrize("double", [False, True], ids=["dqn", "double-dqn"])
def test_huber_loss_on_hand_computed_errors(replayed: dict[str, Batch], double: bool) -> None:
    """smooth L1 (beta 1): e^2 / 2 below 1, |e| - 1/2 above: 0.405, 0.5, 0.125 (DQN); 0.18, 1.0, 0.125 (Double)."""
    expected = {False: {"ordinary": 0.405, "truncated": 0.5, "terminated": 0.125},
                True: {"ordinary": 0.18, "truncated": 1.0, "terminated": 0.125}}[double]
    for kind, loss in expected.items():
        stats = known_q_learner(double_dqn=double, loss="huber").update(replayed[kind])
        assert stats["loss"] == pytest.approx(loss, rel=1e-5), kind


@pytest.mark.parametrize("loss, norm", [("mse", 1.8 * 2 ** 0.5), ("huber", 0.9 * 2 ** 0.5)])
def test_gradient_clipping_reports_the_norm_before_clipping(replayed: dict[str, Batch], loss: str,
                                                            norm: float) -> None:
    """Ordinary transition, DQN, error e = -0.9: wave's slope is 0, so only wave's classifier weight
    (input v = 1) and bias get a gradient, dL/dq each: 2e (MSE) or e (Huber); the norm is that times sqrt 2."""
    agent = known_q_learner(loss=loss, grad_clip=0.1)
    assert agent.update(replayed["ordinary"])["grad_norm"] == pytest.approx(norm, rel=1e-5)
    assert np.isnan(known_q_learner(loss=loss).update(replayed["ordinary"])["grad_norm"])  # not clipping


def test_updates_on_a_fixed_batch_reduce_its_loss() -> None:
    agent = learner(lr=1e-3)
    data = batch(size=8)
    losses = [agent.update(data)["loss"] for _ in range(15)]
    assert losses[-1] < losses[0]
    assert np.isfinite(losses).all()


def test_acting_uses_eval_mode_and_leaves_the_mode_as_it_was() -> None:
    agent = learner()
    rng = np.random.default_rng(3)
    states = rng.integers(0, 256, (2, 8, 198, 198), dtype=np.uint8)
    emotions = np.eye(4, dtype=np.float32)[[1, 3]]
    frames, emotion = states[0], emotions[0]
    with torch.no_grad():  # train mode first: its forward pass moves the running statistics
        train_mode = agent.online(torch.from_numpy(states[:1]), torch.from_numpy(emotions[:1]))[0].numpy()
        agent.online.eval()
        in_a_batch = agent.online(torch.from_numpy(states), torch.from_numpy(emotions))[0].numpy()
        agent.online.train()
    buffers = {k: v.clone() for k, v in agent.online.state_dict().items() if "running" in k or "batches" in k}
    q = agent.q_values(frames, emotion)
    # these inputs tell the modes apart: batch statistics of one state are not the running statistics
    assert np.abs(q - train_mode).max() > 1e-3
    np.testing.assert_allclose(q, in_a_batch, rtol=1e-4, atol=1e-5)  # running statistics: no batch dependence
    for key, value in agent.online.state_dict().items():
        if key in buffers:
            assert torch.equal(value, buffers[key]), f"acting changed {key}"
    assert agent.online.training
    agent.online.eval()
    agent.q_values(frames, emotion)
    assert not agent.online.training
    agent.online.train()
    action, q_act = agent.act(frames, emotion, 0.0, np.random.default_rng(0))
    assert action == int(np.argmax(q)) and q_act is not None


def test_invalid_options_are_refused() -> None:
    for bad in ({"loss": "l1"}, {"optimizer": "sgd"}, {"target_update": "polyak"}, {"tau": 0.0},
                {"precision": "fp16"}):
        with pytest.raises(ValueError):
            learner_config(**bad)


def test_a_bf16_update_stays_close_to_fp32_and_keeps_fp32_weights() -> None:
    """bf16 autocast changes the arithmetic of the passes, not what is learned: same loss within bf16's
    precision (8 bits of mantissa), the same weight step to a few per cent, fp32 weights and Adam state."""
    data = batch(size=8)
    results = {}
    for precision in ("fp32", "bf16"):
        agent = learner(lr=1e-3, precision=precision)
        before = agent.online.fc1[0].weight.detach().clone()
        stats = agent.update(data)
        step = agent.online.fc1[0].weight.detach() - before
        results[precision] = (stats["loss"], step)
        assert all(p.dtype == torch.float32 for p in agent.online.parameters())
        state = agent.optimizer.state_dict()["state"]
        assert all(s["exp_avg"].dtype == torch.float32 for s in state.values())
    (loss32, step32), (loss16, step16) = results["fp32"], results["bf16"]
    assert loss16 == pytest.approx(loss32, rel=0.05)
    assert loss16 != loss32  # autocast did run: bf16 rounding moves the loss
    cosine = torch.nn.functional.cosine_similarity(step32.flatten(), step16.flatten(), dim=0)
    assert cosine > 0.95
