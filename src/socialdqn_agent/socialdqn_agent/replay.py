"""Experience replay that fits the paper's 50,000 transitions of 8x198x198 frames in memory.

The reference kept float32 (s, s') tensors: about 63 GB at 50k (flaw 5). Here each state's frames
are stored once as uint8, a transition holds two state ids (its next state is the following
transition's state), and the frame store is one of:

* ``lz4``: each state LZ4-compressed in memory (the default; rendered frames shrink ~30x);
* ``ram``: a plain uint8 array (fastest, 313 KB per state: for small capacities);
* ``memmap``: a uint8 ``np.memmap`` file on local disk (for camera frames that do not compress).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path

import lz4.block
import numpy as np

STORAGES = ("lz4", "ram", "memmap")


class _ArrayStore:
    """Frames in a (slots, 8, H, W) uint8 array, in RAM or memory-mapped from a file."""

    def __init__(self, slots: int, shape: tuple[int, ...], path: Path | None = None) -> None:
        if path is None:
            self.frames = np.zeros((slots, *shape), np.uint8)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.frames = np.memmap(path, np.uint8, "w+", shape=(slots, *shape))

    def put(self, slot: int, frames: np.ndarray) -> None:
        self.frames[slot] = frames

    def gather(self, slots: np.ndarray, out: np.ndarray) -> None:
        np.take(self.frames, slots, axis=0, out=out)

    def nbytes(self) -> int:
        return self.frames.nbytes

    def state(self) -> np.ndarray:
        return np.asarray(self.frames)

    def load(self, frames: np.ndarray) -> None:
        self.frames[...] = frames


class _Lz4Store:
    """Each state's frames as one LZ4 block; decompression into the batch array at sample time."""

    def __init__(self, slots: int, shape: tuple[int, ...]) -> None:
        self.blocks: list[bytes | None] = [None] * slots
        self.shape = shape

    def put(self, slot: int, frames: np.ndarray) -> None:
        self.blocks[slot] = lz4.block.compress(np.ascontiguousarray(frames, np.uint8).tobytes(), store_size=True)

    def gather(self, slots: np.ndarray, out: np.ndarray) -> None:
        for row, slot in enumerate(slots):
            out[row] = np.frombuffer(lz4.block.decompress(self.blocks[slot]), np.uint8).reshape(self.shape)

    def nbytes(self) -> int:
        return sum(len(block) for block in self.blocks if block is not None)

    def state(self) -> list[bytes | None]:
        return self.blocks

    def load(self, blocks: list[bytes | None]) -> None:
        self.blocks = list(blocks)


@dataclass
class Batch:
    frames: np.ndarray  # (B, 8, H, W) uint8
    emotion: np.ndarray  # (B, C) float32
    action: np.ndarray  # (B,) int64
    reward: np.ndarray  # (B,) float32
    next_frames: np.ndarray
    next_emotion: np.ndarray
    terminated: np.ndarray  # (B,) float32: 1 only for a true terminal (successful handshake)


class ReplayBuffer:
    """Uniform replay over the last ``capacity`` transitions, with shared state storage.

    Call :meth:`start_episode` with the first observation of each episode, then :meth:`add` once
    per step. Truncated steps are stored as non-terminal, so the learner bootstraps from them.
    """

    def __init__(
        self,
        capacity: int,
        num_emotions: int = 4,
        frame_shape: tuple[int, int, int] = (8, 198, 198),
        storage: str = "lz4",
        memmap_path: str | Path | None = None,
        seed: int | None = None,
    ) -> None:
        if capacity < 1:
            raise ValueError("capacity must be positive")
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {STORAGES}, not {storage!r}")
        if storage == "memmap" and memmap_path is None:
            raise ValueError("the memmap storage needs memmap_path")
        self.capacity = capacity
        self.storage = storage
        self.frame_shape = tuple(frame_shape)
        self.num_emotions = num_emotions
        # one state per transition plus one per episode start: room for episodes of >= 4 steps
        self.state_slots = capacity + capacity // 4 + 1
        if storage == "lz4":
            self.store: _ArrayStore | _Lz4Store = _Lz4Store(self.state_slots, self.frame_shape)
        else:
            self.store = _ArrayStore(self.state_slots, self.frame_shape,
                                     Path(memmap_path) if storage == "memmap" else None)
        self.emotions = np.zeros((self.state_slots, num_emotions), np.float32)
        self.state_serial = -1  # serial number of the newest state; slot = serial % state_slots
        self.s_serial = np.zeros(capacity, np.int64)
        self.next_serial = np.zeros(capacity, np.int64)
        self.actions = np.zeros(capacity, np.int64)
        self.rewards = np.zeros(capacity, np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.truncated = np.zeros(capacity, np.bool_)
        self.added = 0  # transitions ever added
        self._current: int | None = None  # serial of the state the next transition starts from
        self.rng = np.random.default_rng(seed)

    # --- writing ---
    def _put_state(self, frames: np.ndarray, emotion: np.ndarray) -> int:
        if frames.shape != self.frame_shape or frames.dtype != np.uint8:
            raise ValueError(f"frames must be uint8 {self.frame_shape}, got {frames.dtype} {frames.shape}")
        if emotion.shape != (self.num_emotions,):
            raise ValueError(f"emotion must have shape ({self.num_emotions},), got {emotion.shape}")
        self.state_serial += 1
        slot = self.state_serial % self.state_slots
        self.store.put(slot, frames)
        self.emotions[slot] = emotion
        return self.state_serial

    def start_episode(self, frames: np.ndarray, emotion: np.ndarray) -> None:
        self._current = self._put_state(frames, emotion)

    def add(self, action: int, reward: float, next_frames: np.ndarray, next_emotion: np.ndarray,
            terminated: bool, truncated: bool) -> None:
        if self._current is None:
            raise RuntimeError("call start_episode() before add()")
        if not np.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward}")
        next_serial = self._put_state(next_frames, next_emotion)
        index = self.added % self.capacity
        self.s_serial[index] = self._current
        self.next_serial[index] = next_serial
        self.actions[index] = action
        self.rewards[index] = reward
        self.terminated[index] = float(terminated)
        self.truncated[index] = truncated
        self.added += 1
        self._current = None if (terminated or truncated) else next_serial

    # --- reading ---
    def _valid_indices(self) -> np.ndarray:
        """Ring indices of transitions whose states have not been overwritten."""
        count = min(self.added, self.capacity)
        oldest_live = self.state_serial - self.state_slots + 1
        order = (np.arange(self.added - count, self.added)) % self.capacity
        return order[self.s_serial[order] >= oldest_live]

    def __len__(self) -> int:
        return int(self._valid_indices().size)

    def sample(self, batch_size: int) -> Batch:
        valid = self._valid_indices()
        if valid.size == 0:
            raise RuntimeError("the replay buffer is empty")
        index = valid[self.rng.integers(0, valid.size, batch_size)]
        s_slots = self.s_serial[index] % self.state_slots
        n_slots = self.next_serial[index] % self.state_slots
        frames = np.empty((batch_size, *self.frame_shape), np.uint8)
        next_frames = np.empty_like(frames)
        self.store.gather(s_slots, frames)
        self.store.gather(n_slots, next_frames)
        return Batch(frames, self.emotions[s_slots], self.actions[index], self.rewards[index], next_frames,
                     self.emotions[n_slots], self.terminated[index])

    def frame_bytes(self) -> int:
        """Bytes held by the frame store (compressed size for lz4)."""
        return self.store.nbytes()

    # --- persistence, for resuming a run ---
    def save(self, path: Path) -> None:
        state = {name: getattr(self, name) for name in ("capacity", "storage", "frame_shape", "num_emotions",
                 "emotions", "state_serial", "s_serial", "next_serial", "actions", "rewards", "terminated",
                 "truncated", "added", "_current")}
        state["frames"] = self.store.state()
        state["rng"] = self.rng.bit_generator.state
        tmp = path.with_suffix(path.suffix + ".tmp")
        with open(tmp, "wb") as handle:
            pickle.dump(state, handle, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(path)

    def load(self, path: Path) -> None:
        with open(path, "rb") as handle:
            state = pickle.load(handle)  # noqa: S301 - our own run folder
        for key in ("capacity", "storage", "num_emotions"):
            if state[key] != getattr(self, key):
                raise ValueError(f"saved replay has {key}={state[key]!r}, this run uses {getattr(self, key)!r}")
        self.store.load(state.pop("frames"))
        self.rng.bit_generator.state = state.pop("rng")
        for key, value in state.items():
            setattr(self, key, value)
