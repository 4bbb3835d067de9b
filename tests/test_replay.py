"""Replay: shared state storage, wrap-around, terminated vs truncated, the three stores, persistence."""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
from socialdqn_agent.replay import ReplayBuffer, ReplayFileError, saved_files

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


def make(storage: str, capacity: int, tmp_path: Path, map_name: str = "frames.u8") -> ReplayBuffer:
    return ReplayBuffer(capacity, frame_shape=SHAPE, storage=storage,
                        memmap_path=tmp_path / map_name if storage == "memmap" else None, seed=0)


def contents(buffer: ReplayBuffer) -> list[tuple[int, int, float, int, float, bool]]:
    """Every stored transition, oldest first, as (state, action, reward, next state, terminated, truncated)."""
    batch_index = buffer._valid_indices()
    frames = np.empty((batch_index.size, *SHAPE), np.uint8)
    next_frames = np.empty_like(frames)
    buffer.store.gather(buffer.s_slot[batch_index], frames)
    buffer.store.gather(buffer.next_slot[batch_index], next_frames)
    return [(int(f[0, 0, 0]), int(buffer.actions[i]), float(buffer.rewards[i]), int(n[0, 0, 0]),
             float(buffer.terminated[i]), bool(buffer.truncated[i]))
            for f, n, i in zip(frames, next_frames, batch_index, strict=True)]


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
    assert buffer.state_count() == 12  # 10 transitions + 2 episode starts, not 20 states


def test_truncation_is_stored_as_non_terminal(tmp_path: Path) -> None:
    buffer = make("ram", 100, tmp_path)
    fill(buffer, [3, 4])  # odd length ends truncated, even length terminated
    ends = {int(buffer.s_slot[i]): (buffer.terminated[i], buffer.truncated[i]) for i in range(7)}
    assert ends[2] == (0.0, True)
    assert ends[7] == (1.0, False)
    assert buffer.terminated.sum() == 1


@pytest.mark.parametrize("storage", ["lz4", "ram", "memmap"])
def test_one_step_episodes_keep_capacity_transitions(storage: str, tmp_path: Path) -> None:
    buffer = make(storage, 10, tmp_path)
    expected = fill(buffer, [1] * 30)  # worst case: every episode one step, two states per transition
    assert len(buffer) == 10
    assert buffer.state_count() == 20
    # episode k of one step goes from state 2k to 2k + 1 (values as fill() makes them); the last 10 stay
    assert [(s, n) for s, _, n in expected[-10:]] == [(2 * k, 2 * k + 1) for k in range(20, 30)]
    assert [(s, n) for s, _, _, n, _, _ in contents(buffer)] == [(2 * k, 2 * k + 1) for k in range(20, 30)]
    batch = buffer.sample(512)
    pairs = set(zip(batch.frames[:, 0, 0, 0].tolist(), batch.next_frames[:, 0, 0, 0].tolist(), strict=True))
    assert pairs == {(2 * k, 2 * k + 1) for k in range(20, 30)}


def test_mixed_episode_lengths_always_keep_capacity_transitions(tmp_path: Path) -> None:
    buffer = make("ram", 7, tmp_path)
    lengths = np.random.default_rng(1).choice([1, 1, 2, 5], 40).tolist()
    expected = fill(buffer, lengths)
    assert len(buffer) == 7
    assert [(s, a, n) for s, a, _, n, _, _ in contents(buffer)] == expected[-7:]
    assert buffer.frame_bytes() <= (2 * 7 + 1) * int(np.prod(SHAPE))


def test_abandoned_episode_starts_free_their_slot(tmp_path: Path) -> None:
    buffer = make("ram", 5, tmp_path)
    for value in range(50):
        buffer.start_episode(*state(value))
    assert buffer.state_count() == 1
    assert buffer.frame_bytes() == int(np.prod(SHAPE))  # one slot, reused
    buffer.add(1, 1.0, *state(77), terminated=True, truncated=False)
    assert contents(buffer) == [(49, 1, 1.0, 77, 1.0, False)]


def test_long_episodes_touch_only_the_slots_they_need(tmp_path: Path) -> None:
    buffer = make("ram", 50, tmp_path)
    fill(buffer, [25] * 8)
    # at most: two whole 25-step episodes (26 states each) and the next episode's start = 53 slots,
    # not the 2 * 50 + 1 reserved for one-step episodes; at the end episodes 7 and 8 are held
    assert buffer.frame_bytes() == 53 * int(np.prod(SHAPE))
    assert buffer.state_count() == 52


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


@pytest.mark.parametrize("storage", ["lz4", "ram", "memmap"])
def test_save_and_load_resume_exactly(storage: str, tmp_path: Path) -> None:
    """A restored buffer holds the same transitions and goes on exactly as the saved one did."""
    buffer = make(storage, 40, tmp_path)
    fill(buffer, [6, 7, 8, 1, 1, 30])  # wraps: slots have been freed and reused
    buffer.start_episode(*state(200))  # an episode in progress at the save
    buffer.add(2, 2.0, *state(201), terminated=False, truncated=False)
    saved = contents(buffer)
    buffer.save(tmp_path / "replay.npz")
    expected = buffer.sample(16)
    # training goes on writing into the live store (for memmap: into the same map file)
    buffer.add(3, 3.0, *state(202), terminated=False, truncated=True)
    fill(buffer, [9, 9, 9, 9, 9])
    later = buffer.sample(16)

    restored = make(storage, 40, tmp_path, map_name="other.u8")
    restored.load(tmp_path / "replay.npz")
    assert contents(restored) == saved
    assert saved[-1] == (200, 2, 2.0, 201, 0.0, False)
    again = restored.sample(16)
    for name in ("frames", "emotion", "action", "reward", "next_frames", "next_emotion", "terminated"):
        np.testing.assert_array_equal(getattr(expected, name), getattr(again, name), err_msg=name)
    restored.add(3, 3.0, *state(202), terminated=False, truncated=True)
    fill(restored, [9, 9, 9, 9, 9])
    assert contents(restored) == contents(buffer)
    np.testing.assert_array_equal(restored.sample(16).frames, later.frames)
    assert restored.frame_bytes() == buffer.frame_bytes()


@pytest.mark.parametrize("storage", ["ram", "lz4"])
def test_a_store_of_many_slots_saves_and_loads_exactly(storage: str, tmp_path: Path) -> None:
    buffer = make(storage, 700, tmp_path)
    fill(buffer, [1] * 800)  # 1,400 states held: the ram store spans three of its 512-slot arrays
    assert buffer.state_count() == 1400
    buffer.save(tmp_path / "replay.npz")
    restored = make(storage, 700, tmp_path)
    restored.load(tmp_path / "replay.npz")
    assert contents(restored) == contents(buffer)
    assert [(s, n) for s, _, _, n, _, _ in contents(restored)][-1] == (2 * 799 % 256, (2 * 799 + 1) % 256)
    np.testing.assert_array_equal(restored.sample(64).frames, buffer.sample(64).frames)


def test_memmap_save_snapshots_only_the_used_frames(tmp_path: Path) -> None:
    shape = (8, 64, 64)  # 32 KiB per state
    buffer = ReplayBuffer(100, frame_shape=shape, storage="memmap", memmap_path=tmp_path / "frames.u8")
    buffer.start_episode(np.ones(shape, np.uint8), state(0)[1])
    for step in range(54):
        buffer.add(0, 0.0, np.full(shape, step, np.uint8), state(0)[1], terminated=step == 53, truncated=False)
    buffer.save(tmp_path / "replay.npz")
    replay, snapshot = saved_files(tmp_path / "replay.npz")
    assert snapshot.stat().st_size == 55 * 32768  # the 55 states written, not the map's 201 slots
    assert replay.stat().st_size < 32768  # indices only: smaller than one state's frames
    assert (tmp_path / "frames.u8").stat().st_size == 201 * 32768  # the live map keeps its size


def test_a_pickle_placed_as_the_replay_file_is_refused_and_never_run(tmp_path: Path) -> None:
    marker = tmp_path / "code-ran"

    class Payload:
        def __reduce__(self) -> tuple:
            return os.mkdir, (str(marker),)

    path = tmp_path / "replay.npz"
    path.write_bytes(pickle.dumps({"capacity": 40, "frames": Payload()}))
    buffer = make("lz4", 40, tmp_path)
    with pytest.raises(ReplayFileError, match="not a readable replay file"):
        buffer.load(path)
    assert not marker.exists()


def test_an_npz_holding_a_pickled_object_array_is_refused(tmp_path: Path) -> None:
    buffer = make("lz4", 40, tmp_path)
    fill(buffer, [3])
    buffer.save(tmp_path / "replay.npz")
    with np.load(tmp_path / "replay.npz") as npz:
        arrays = {name: npz[name] for name in npz.files}
    arrays["rewards"] = np.array([object()] * 40, dtype=object)
    with open(tmp_path / "evil.npz", "wb") as handle:
        np.savez(handle, **arrays)  # numpy pickles object arrays when writing
    with pytest.raises(ReplayFileError, match="allow_pickle"):
        make("lz4", 40, tmp_path).load(tmp_path / "evil.npz")


def _rewrite(path: Path, **changes: object) -> None:
    """Rewrite a saved replay with some members replaced (header fields via ``header=``)."""
    import json

    with np.load(path) as npz:
        arrays = {name: npz[name] for name in npz.files}
    header = json.loads(str(arrays["header"]))
    header.update(changes.pop("header", {}))
    arrays.update(changes, header=np.array(json.dumps(header)))
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


@pytest.mark.parametrize(("damage", "message"), [
    ("truncated", "not a readable replay file"),
    ("flipped", "not a readable replay file"),
    ("random", "not a readable replay file"),
    ("missing", "no replay file"),
    ("format", "no SocialDQN replay header"),
    ("capacity", "capacity=41"),
    ("slot", "points outside the stored states"),
    ("free", "free slots do not match"),
    ("block", "lz4 block does not hold one state"),
    ("dtype", "rewards missing or not float32"),
])
def test_a_wrong_or_damaged_replay_file_is_refused_and_changes_nothing(damage: str, message: str,
                                                                      tmp_path: Path) -> None:
    source = make("lz4", 40, tmp_path)
    fill(source, [5, 6])
    path = tmp_path / "replay.npz"
    source.save(path)
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flipped":  # one byte inside the stored block data: the zip's CRC catches it
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("blocks.npy")
        at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
        path.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:])
    elif damage == "random":
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))
    elif damage == "missing":
        path.unlink()
    elif damage == "format":
        _rewrite(path, header={"format": "something-else"})
    elif damage == "capacity":
        _rewrite(path, header={"capacity": 41})
    elif damage == "slot":
        _rewrite(path, s_slot=np.full(40, 999, np.int64))
    elif damage == "free":
        _rewrite(path, free=np.array([0], np.int64))
    elif damage == "block":
        with np.load(path) as npz:
            blocks = npz["blocks"].copy()
        blocks[0] ^= 0xFF  # the first block's stored size
        _rewrite(path, blocks=blocks)
    elif damage == "dtype":
        with np.load(path) as npz:
            rewards = npz["rewards"].astype(np.float64)
        _rewrite(path, rewards=rewards)
    buffer = make("lz4", 40, tmp_path)
    fill(buffer, [2])
    before = contents(buffer)
    with pytest.raises(ReplayFileError, match=message):
        buffer.load(path)
    assert contents(buffer) == before and len(buffer) == 2


def test_memmap_snapshot_missing_is_refused(tmp_path: Path) -> None:
    buffer = make("memmap", 40, tmp_path)
    fill(buffer, [5])
    buffer.save(tmp_path / "replay.npz")
    saved_files(tmp_path / "replay.npz")[1].unlink()
    with pytest.raises(ReplayFileError, match="frames snapshot .* is missing"):
        make("memmap", 40, tmp_path, map_name="other.u8").load(tmp_path / "replay.npz")


@pytest.mark.parametrize("storage", ["lz4", "memmap"])
def test_an_interrupted_save_leaves_the_previous_replay_usable(storage: str, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "replay.npz"
    buffer = make(storage, 40, tmp_path)
    fill(buffer, [5])
    buffer.save(path)
    saved = contents(buffer)
    fill(buffer, [7, 7])

    def crash(handle: object, **arrays: object) -> None:  # the process dies while writing the file
        handle.write(b"PK\x03\x04partial")
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(np, "savez", crash)
        with pytest.raises(KeyboardInterrupt):
            buffer.save(path)
    restored = make(storage, 40, tmp_path, map_name="other.u8")
    restored.load(path)
    assert contents(restored) == saved
    buffer.save(path)  # the next complete save removes what the interrupted one left
    assert len(saved_files(path)) == (2 if storage == "memmap" else 1)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_lz4_store_compresses_rendered_frames() -> None:
    from sim_human.env import SocialEnv

    env = SocialEnv()
    obs, _ = env.reset(seed=3)
    buffer = ReplayBuffer(10)
    buffer.start_episode(obs["frames"], obs["emotion"])
    assert buffer.frame_bytes() < obs["frames"].nbytes / 5
