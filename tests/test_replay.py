"""Replay: shared state storage, wrap-around, terminated vs truncated, the three stores, persistence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from socialdqn_agent.replay import ReplayBuffer

SHAPE = (8, 6, 6)  # small frames keep these tests fast; the logic does not depend on the size


def state(value: int) -> tuple[np.ndarray, np.ndarray]:
    """A state whose frames all hold ``value`` and whose emotion encodes it too."""
    emotion = np.zeros(4, np.float32)
    emotion[value % 4] = 1.0
    return np.full(SHAPE, value % 256, np.uint8), emotion


def fill(buffer: ReplayBuffer, episodes: list[int]) -> list[tuple[int, int, int]]:
    """Episodes of the given lengths; returns (state, action, next_state) values in order."""
    value, expected = 0, []
    for length in episodes:
        buffer.start_episode(*state(value))
        for step in range(length):
            nxt = value + 1
            last = step == length - 1
            buffer.add(nxt % 4, float(nxt), *state(nxt), terminated=last and length % 2 == 0,
                       truncated=last and length % 2 == 1)
            expected.append((value, nxt % 4, nxt))
            value = nxt
        value += 1  # the next episode starts from a fresh state
    return expected


def make(storage: str, capacity: int, tmp_path: Path) -> ReplayBuffer:
    return ReplayBuffer(capacity, frame_shape=SHAPE, storage=storage,
                        memmap_path=tmp_path / "frames.u8" if storage == "memmap" else None, seed=0)


@pytest.mark.parametrize("storage", ["lz4", "ram", "memmap"])
def test_samples_pair_each_state_with_its_own_next_state(storage: str, tmp_path: Path) -> None:
    buffer = make(storage, 100, tmp_path)
    fill(buffer, [3, 4, 5])
    assert len(buffer) == 12
    batch = buffer.sample(256)
    assert batch.frames.dtype == np.uint8 and batch.frames.shape == (256, *SHAPE)
    first, nxt = batch.frames[:, 0, 0, 0].astype(int), batch.next_frames[:, 0, 0, 0].astype(int)
    np.testing.assert_array_equal(nxt, first + 1)
    np.testing.assert_array_equal(batch.reward, nxt.astype(np.float32))
    np.testing.assert_array_equal(batch.action, nxt % 4)
    np.testing.assert_array_equal(batch.emotion.argmax(1), first % 4)


def test_one_new_state_per_transition_plus_one_per_episode(tmp_path: Path) -> None:
    buffer = make("ram", 100, tmp_path)
    fill(buffer, [5, 5])
    assert buffer.state_serial + 1 == 12  # 10 transitions + 2 episode starts, not 20 states


def test_truncation_is_stored_as_non_terminal(tmp_path: Path) -> None:
    buffer = make("ram", 100, tmp_path)
    fill(buffer, [3, 4])  # odd length ends truncated, even length terminated
    ends = {int(buffer.s_serial[i]): (buffer.terminated[i], buffer.truncated[i]) for i in range(7)}
    assert ends[2] == (0.0, True)
    assert ends[7] == (1.0, False)
    assert buffer.terminated.sum() == 1


def test_wrap_around_keeps_only_transitions_whose_states_survive(tmp_path: Path) -> None:
    buffer = make("lz4", 10, tmp_path)
    expected = fill(buffer, [1] * 30)  # worst case: every episode one step, two states per transition
    assert 0 < len(buffer) <= 10
    batch = buffer.sample(64)
    valid = {(s, n) for s, _, n in expected[-len(buffer):]}
    pairs = set(zip(batch.frames[:, 0, 0, 0].tolist(), batch.next_frames[:, 0, 0, 0].tolist(), strict=True))
    assert pairs <= {(s % 256, n % 256) for s, n in valid}


def test_long_run_keeps_capacity_transitions(tmp_path: Path) -> None:
    buffer = make("lz4", 50, tmp_path)
    fill(buffer, [25] * 8)
    assert len(buffer) == 50


def test_bad_input_is_refused(tmp_path: Path) -> None:
    buffer = make("ram", 10, tmp_path)
    with pytest.raises(RuntimeError, match="start_episode"):
        buffer.add(0, 0.0, *state(1), terminated=False, truncated=False)
    buffer.start_episode(*state(0))
    with pytest.raises(ValueError, match="frames must be uint8"):
        buffer.add(0, 0.0, np.zeros(SHAPE, np.float32), state(1)[1], terminated=False, truncated=False)
    with pytest.raises(ValueError, match="finite"):
        buffer.add(0, float("nan"), *state(1), terminated=False, truncated=False)
    with pytest.raises(ValueError, match="storage"):
        ReplayBuffer(10, storage="zip")


@pytest.mark.parametrize("storage", ["lz4", "ram"])
def test_save_and_load_restore_contents_and_sampling(storage: str, tmp_path: Path) -> None:
    buffer = make(storage, 40, tmp_path)
    fill(buffer, [6, 7, 8])
    buffer.save(tmp_path / "replay.pkl")
    expected = buffer.sample(16)
    restored = make(storage, 40, tmp_path)
    restored.load(tmp_path / "replay.pkl")
    again = restored.sample(16)
    np.testing.assert_array_equal(expected.frames, again.frames)
    np.testing.assert_array_equal(expected.action, again.action)
    assert len(restored) == len(buffer)


def test_lz4_store_compresses_rendered_frames() -> None:
    from sim_human.env import SocialEnv

    env = SocialEnv()
    obs, _ = env.reset(seed=3)
    buffer = ReplayBuffer(10)
    buffer.start_episode(obs["frames"], obs["emotion"])
    assert buffer.frame_bytes() < obs["frames"].nbytes / 5
