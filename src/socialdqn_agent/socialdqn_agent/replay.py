"""Experience replay that fits the paper's 50,000 transitions of 8x198x198 frames in memory.

The reference kept float32 (s, s') tensors: about 63 GB at 50k (flaw 5 of ``docs/reference-implementation.md`` §5).
Here each state's frames are stored once as uint8, a transition holds two state slots (its next state is usually the
following transition's state), and the frame store is one of:

* ``lz4``: each state LZ4-compressed in memory (the default; rendered frames shrink ~30x);
* ``ram``: a plain uint8 array (fastest, 313 KB per state: for small capacities);
* ``memmap``: a uint8 ``np.memmap`` file on local disk (for camera frames that do not compress).

A state's slot is reference-counted and freed when the last transition (or the episode in
progress) using it is overwritten, so ``capacity`` transitions always fit: the store has the
worst case's ``2 * capacity + 1`` slots (one-step episodes), and freed slots are reused before new
ones, so only the slots ever needed at once are touched (about ``1.05 * capacity`` at 20 steps per
episode): the ram store allocates in chunks as slots are first used, the memmap file stays sparse.

:meth:`ReplayBuffer.save` writes a numpy ``.npz`` (read back with ``allow_pickle=False``: no code
can come from it) with a JSON header; a memmap store's used frames go to a separate snapshot file,
a reflink (copy-on-write) where the filesystem has one, otherwise a real copy, so training that
goes on writing into the live map never changes a saved replay.
"""

from __future__ import annotations

import errno
import fcntl
import glob
import json
import os
import re
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lz4.block
import numpy as np
from socialdqn_common.state import FRAME_SIZE, FRAMES

STORAGES = ("lz4", "ram", "memmap")
FORMAT = "socialdqn-replay"
VERSION = 1
_FICLONE = 0x40049409  # linux/fs.h _IOW(0x94, 9, int): share the source's blocks copy-on-write
_COPY_CHUNK = 64 * 2**20
_RAM_CHUNK = 512  # slots per array of the ram store: 153 MiB at 8x198x198
_TOKEN = re.compile(r"[0-9a-f]{32}")


class ReplayFileError(ValueError):
    """A replay file that cannot be used here, with the reason."""


def _check(condition: bool, path: Path, reason: str) -> None:
    if not condition:
        raise ReplayFileError(f"{path} is not a usable replay file: {reason}")


def _snapshot_path(path: Path, token: str) -> Path:
    """The memmap frames saved with ``path``; a fresh token per save never clobbers the previous pair."""
    return path.with_name(f"{path.name}.{token}.frames")


def saved_files(path: str | Path) -> list[Path]:
    """The files a completed :meth:`ReplayBuffer.save` to ``path`` left: the ``.npz`` and any memmap snapshot."""
    path = Path(path)
    return [path, *path.parent.glob(f"{glob.escape(path.name)}.*.frames")]


def _copy_prefix(source: Path, target: Path, nbytes: int, durable: bool) -> None:
    """Write the first ``nbytes`` of ``source`` to a new file ``target``, independent of later writes.

    A hard link would share later writes into ``source``. A reflink shares the blocks copy-on-write
    (btrfs, XFS, ...; the filesystem writes back the source's dirty pages, memory-map writes
    included, before sharing); elsewhere the kernel copies (``copy_file_range``), and as a last
    resort Python does. Copies read the page cache, so no msync of the map is needed first.
    """
    src = os.open(source, os.O_RDONLY)
    try:
        dst = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            try:
                fcntl.ioctl(dst, _FICLONE, src)
                os.ftruncate(dst, nbytes)
            except OSError:  # no reflink on this filesystem (ext4, tmpfs) or across filesystems
                _copy_bytes(src, dst, nbytes)
            if durable:
                os.fsync(dst)
        finally:
            os.close(dst)
    finally:
        os.close(src)


def _copy_bytes(src: int, dst: int, nbytes: int) -> None:
    copied, kernel = 0, True
    while copied < nbytes:
        count = min(_COPY_CHUNK, nbytes - copied)
        if kernel:
            try:
                done = os.copy_file_range(src, dst, count, copied, copied)
            except OSError as error:
                if error.errno not in (errno.EXDEV, errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):
                    raise
                kernel = False
                continue
        else:
            done = os.pwrite(dst, os.pread(src, count, copied), copied)
        if done == 0:
            raise OSError(f"copying replay frames: source ended after {copied} of {nbytes} bytes")
        copied += done


class _RamStore:
    """Frames in uint8 arrays of ``_RAM_CHUNK`` slots, allocated as slots are first used.

    One array of the worst case's ``2 * capacity + 1`` slots would be refused at the paper's 50,000
    (29 GiB) on a machine whose RAM could hold the ~1.05 * capacity slots actually used.
    """

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.chunks: list[np.ndarray] = []
        self.shape = shape

    def put(self, slot: int, frames: np.ndarray) -> None:
        while len(self.chunks) <= slot // _RAM_CHUNK:
            self.chunks.append(np.zeros((_RAM_CHUNK, *self.shape), np.uint8))
        self.chunks[slot // _RAM_CHUNK][slot % _RAM_CHUNK] = frames

    def release(self, slot: int) -> None:
        """Nothing to free: the slot's bytes are overwritten when it is reused."""

    def gather(self, slots: np.ndarray, out: np.ndarray) -> None:
        for row, slot in enumerate(slots):
            out[row] = self.chunks[slot // _RAM_CHUNK][slot % _RAM_CHUNK]

    def nbytes(self, used: int, live: np.ndarray) -> int:
        return used * int(np.prod(self.shape))

    @staticmethod
    def _parts(used: int) -> dict[str, int]:
        """Member name -> slots, one ``.npz`` member per chunk (no 16 GB concatenation at save)."""
        return {f"frames{i}": min(_RAM_CHUNK, used - i * _RAM_CHUNK) for i in range(-(-used // _RAM_CHUNK))}

    def save_arrays(self, used: int, path: Path, token: str) -> dict[str, np.ndarray]:
        return {name: self.chunks[i][:count] for i, (name, count) in enumerate(self._parts(used).items())}

    def check(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str, live: np.ndarray) -> None:
        for name, count in self._parts(used).items():
            frames = arrays.get(name)
            _check(isinstance(frames, np.ndarray) and frames.dtype == np.uint8
                   and frames.shape == (count, *self.shape), path, f"{name} missing or of the wrong shape")

    def restore(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str) -> None:
        parts = self._parts(used)
        self.chunks = self.chunks[:len(parts)]
        for i, (name, count) in enumerate(parts.items()):
            if i == len(self.chunks):
                self.chunks.append(np.zeros((_RAM_CHUNK, *self.shape), np.uint8))
            self.chunks[i][:count] = arrays[name]


class _MapStore:
    """Frames in a uint8 ``np.memmap`` file of all slots (sparse until written); saves snapshot the used part."""

    def __init__(self, slots: int, shape: tuple[int, ...], path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.frames = np.memmap(path, np.uint8, "w+", shape=(slots, *shape))

    def put(self, slot: int, frames: np.ndarray) -> None:
        self.frames[slot] = frames

    def release(self, slot: int) -> None:
        """Nothing to free: the slot's bytes are overwritten when it is reused."""

    def gather(self, slots: np.ndarray, out: np.ndarray) -> None:
        np.take(self.frames, slots, axis=0, out=out)

    def nbytes(self, used: int, live: np.ndarray) -> int:
        return used * self.frames[0].nbytes

    def save_arrays(self, used: int, path: Path, token: str) -> dict[str, np.ndarray]:
        snapshot = _snapshot_path(path, token)
        if snapshot.resolve() == self.path.resolve():
            raise ValueError(f"the replay snapshot {snapshot} would overwrite the live memory map")
        tmp = snapshot.with_name(f".{snapshot.name}.tmp")
        _copy_prefix(self.path, tmp, used * self.frames[0].nbytes, durable=True)
        os.replace(tmp, snapshot)
        return {}

    def check(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str, live: np.ndarray) -> None:
        snapshot = _snapshot_path(path, token)
        size = snapshot.stat().st_size if snapshot.is_file() else -1
        _check(size == used * self.frames[0].nbytes, path,
               f"its frames snapshot {snapshot.name} is missing or has {size} bytes, "
               f"expected {used * self.frames[0].nbytes}")

    def restore(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str) -> None:
        """Copy the snapshot in as the new live map (a reflink where possible), then map it."""
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        _copy_prefix(_snapshot_path(path, token), tmp, used * self.frames[0].nbytes, durable=False)
        os.truncate(tmp, self.frames.nbytes)
        shape = self.frames.shape
        os.replace(tmp, self.path)
        self.frames = np.memmap(self.path, np.uint8, "r+", shape=shape)


class _Lz4Store:
    """Each state's frames as one LZ4 block; decompression into the batch array at sample time."""

    def __init__(self, slots: int, shape: tuple[int, ...]) -> None:
        self.blocks: list[bytes | None] = [None] * slots
        self.shape = shape
        self.state_bytes = int(np.prod(shape))

    def put(self, slot: int, frames: np.ndarray) -> None:
        self.blocks[slot] = lz4.block.compress(np.ascontiguousarray(frames, np.uint8).tobytes(), store_size=True)

    def release(self, slot: int) -> None:
        self.blocks[slot] = None

    def gather(self, slots: np.ndarray, out: np.ndarray) -> None:
        for row, slot in enumerate(slots):
            out[row] = np.frombuffer(lz4.block.decompress(self.blocks[slot]), np.uint8).reshape(self.shape)

    def nbytes(self, used: int, live: np.ndarray) -> int:
        return sum(len(self.blocks[slot]) for slot in live)

    def save_arrays(self, used: int, path: Path, token: str) -> dict[str, np.ndarray]:
        """All blocks as one byte array; block ``i`` is ``data[offsets[i]:offsets[i + 1]]`` (empty: free)."""
        blocks = [block or b"" for block in self.blocks[:used]]
        offsets = np.zeros(used + 1, np.int64)
        np.cumsum([len(block) for block in blocks], out=offsets[1:])
        return {"blocks": np.frombuffer(b"".join(blocks), np.uint8), "offsets": offsets}

    def check(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str, live: np.ndarray) -> None:
        data, offsets = arrays.get("blocks"), arrays.get("offsets")
        _check(isinstance(data, np.ndarray) and data.dtype == np.uint8 and data.ndim == 1
               and isinstance(offsets, np.ndarray) and offsets.dtype == np.int64 and offsets.shape == (used + 1,),
               path, "lz4 blocks or offsets missing or of the wrong type")
        lengths = np.diff(offsets)
        _check(offsets[0] == 0 and offsets[-1] == data.size and bool((lengths >= 0).all()), path,
               "lz4 block offsets do not cover the block data")
        held = np.zeros(used, np.bool_)
        held[live] = True
        _check(bool(((lengths > 0) == held).all()), path, "lz4 blocks do not match the states in use")
        starts = offsets[live]
        _check(bool((lengths[live] > 4).all()), path, "an lz4 block is too short")
        sizes = data[starts[:, None] + np.arange(4)].astype(np.int64) @ (256 ** np.arange(4))
        _check(bool((sizes == self.state_bytes).all()), path, "an lz4 block does not hold one state's frames")

    def restore(self, used: int, arrays: dict[str, np.ndarray], path: Path, token: str) -> None:
        raw, offsets = arrays["blocks"].tobytes(), arrays["offsets"].tolist()
        held = [raw[start:end] or None for start, end in zip(offsets[:-1], offsets[1:], strict=True)]
        self.blocks = held + [None] * (len(self.blocks) - used)


@dataclass
class Batch:
    frames: np.ndarray  # (B, 8, H, W) uint8
    emotion: np.ndarray  # (B, C) float32
    action: np.ndarray  # (B,) int64
    reward: np.ndarray  # (B,) float32
    next_frames: np.ndarray
    next_emotion: np.ndarray
    terminated: np.ndarray  # (B,) float32: 1 only for a true terminal (successful handshake)


# the per-transition arrays of the ring and their dtypes, saved and checked by name
_RING = {"s_slot": np.int64, "next_slot": np.int64, "actions": np.int64, "rewards": np.float32,
         "terminated": np.float32, "truncated": np.bool_}


class ReplayBuffer:
    """Uniform replay over the last ``capacity`` transitions, with shared state storage.

    Call :meth:`start_episode` with the first observation of each episode, then :meth:`add` once
    per step. Truncated steps are stored as non-terminal, so the learner bootstraps from them.
    """

    def __init__(
        self,
        capacity: int,
        num_emotions: int = 4,
        frame_shape: tuple[int, int, int] = (FRAMES, FRAME_SIZE, FRAME_SIZE),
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
        # worst case, one-step episodes: each of the capacity transitions has its own two states,
        # plus the start of the episode in progress
        self.state_slots = 2 * capacity + 1
        if storage == "lz4":
            self.store: _RamStore | _MapStore | _Lz4Store = _Lz4Store(self.state_slots, self.frame_shape)
        elif storage == "ram":
            self.store = _RamStore(self.frame_shape)
        else:
            self.store = _MapStore(self.state_slots, self.frame_shape, Path(memmap_path))
        self.emotions = np.zeros((self.state_slots, num_emotions), np.float32)
        self.refs = np.zeros(self.state_slots, np.int32)  # transitions (and the episode) using each slot
        self.free: list[int] = []  # released slots, reused last-in first-out before any new slot
        self.used = 0  # slots ever taken: [0, used) are live or free
        for name, dtype in _RING.items():
            setattr(self, name, np.zeros(capacity, dtype))
        self.added = 0  # transitions ever added
        self._current: int | None = None  # slot of the state the next transition starts from
        self.rng = np.random.default_rng(seed)

    # --- writing ---
    def _check_state(self, frames: np.ndarray, emotion: np.ndarray) -> None:
        if frames.shape != self.frame_shape or frames.dtype != np.uint8:
            raise ValueError(f"frames must be uint8 {self.frame_shape}, got {frames.dtype} {frames.shape}")
        if emotion.shape != (self.num_emotions,):
            raise ValueError(f"emotion must have shape ({self.num_emotions},), got {emotion.shape}")

    def _put_state(self, frames: np.ndarray, emotion: np.ndarray) -> int:
        """A slot holding the state, with one reference (the caller's)."""
        if self.free:
            slot = self.free.pop()
        else:
            slot, self.used = self.used, self.used + 1
        self.store.put(slot, frames)
        self.emotions[slot] = emotion
        self.refs[slot] = 1
        return slot

    def _release(self, slot: int) -> None:
        self.refs[slot] -= 1
        if self.refs[slot] == 0:
            self.store.release(slot)
            self.free.append(slot)

    def start_episode(self, frames: np.ndarray, emotion: np.ndarray) -> None:
        self._check_state(frames, emotion)
        if self._current is not None:  # an episode left without its end: its start may go
            self._release(self._current)
        self._current = self._put_state(frames, emotion)

    def add(self, action: int, reward: float, next_frames: np.ndarray, next_emotion: np.ndarray,
            terminated: bool, truncated: bool) -> None:
        if self._current is None:
            raise RuntimeError("call start_episode() before add()")
        if not np.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward}")
        self._check_state(next_frames, next_emotion)
        index = self.added % self.capacity
        if self.added >= self.capacity:  # the oldest transition goes first, so 2 * capacity + 1 slots suffice
            self._release(int(self.s_slot[index]))
            self._release(int(self.next_slot[index]))
        next_slot = self._put_state(next_frames, next_emotion)
        self.s_slot[index] = self._current  # the episode's reference to its state passes to the transition
        self.next_slot[index] = next_slot
        self.actions[index] = action
        self.rewards[index] = reward
        self.terminated[index] = float(terminated)
        self.truncated[index] = truncated
        self.added += 1
        if terminated or truncated:
            self._current = None
        else:
            self.refs[next_slot] += 1
            self._current = next_slot

    # --- reading ---
    def _valid_indices(self) -> np.ndarray:
        """Ring indices of the stored transitions, oldest first."""
        count = min(self.added, self.capacity)
        return np.arange(self.added - count, self.added) % self.capacity

    def __len__(self) -> int:
        return min(self.added, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        valid = self._valid_indices()
        if valid.size == 0:
            raise RuntimeError("the replay buffer is empty")
        index = valid[self.rng.integers(0, valid.size, batch_size)]
        s_slots = self.s_slot[index]
        n_slots = self.next_slot[index]
        frames = np.empty((batch_size, *self.frame_shape), np.uint8)
        next_frames = np.empty_like(frames)
        self.store.gather(s_slots, frames)
        self.store.gather(n_slots, next_frames)
        return Batch(frames, self.emotions[s_slots], self.actions[index], self.rewards[index], next_frames,
                     self.emotions[n_slots], self.terminated[index])

    def state_count(self) -> int:
        """States held now (each stored once, however many transitions share it)."""
        return self.used - len(self.free)

    def frame_bytes(self) -> int:
        """Bytes held by the frame store: compressed live states for lz4, slots ever written otherwise."""
        return self.store.nbytes(self.used, np.flatnonzero(self.refs[:self.used]))

    # --- persistence, for resuming a run ---
    def save(self, path: str | Path) -> None:
        """Write the buffer atomically to ``path`` (``.npz``; a memmap store adds a frames snapshot beside it)."""
        path = Path(path)
        token = secrets.token_hex(16)
        header = {"format": FORMAT, "version": VERSION, "storage": self.storage, "capacity": self.capacity,
                  "num_emotions": self.num_emotions, "frame_shape": list(self.frame_shape), "added": self.added,
                  "used": self.used, "current": -1 if self._current is None else self._current,
                  "rng": self.rng.bit_generator.state, "token": token}
        arrays = {name: getattr(self, name) for name in _RING}
        arrays.update(self.store.save_arrays(self.used, path, token))
        tmp = path.with_name(f".{path.name}.tmp")
        with open(tmp, "wb") as handle:
            np.savez(handle, header=np.array(json.dumps(header)), emotions=self.emotions[:self.used],
                     free=np.array(self.free, np.int64), **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        for stale in saved_files(path)[1:]:  # snapshots of earlier or interrupted saves to this path
            if stale != _snapshot_path(path, token):
                stale.unlink()

    def load(self, path: str | Path) -> None:
        """Restore a buffer saved by :meth:`save`; a wrong or damaged file raises :class:`ReplayFileError`.

        Everything is checked before anything changes, so a refused file leaves this buffer as it was.
        """
        path = Path(path)
        if not path.is_file():
            raise ReplayFileError(f"no replay file at {path}")
        try:
            with np.load(path, allow_pickle=False) as npz:  # object arrays (pickles) are refused here
                arrays = {name: npz[name] for name in npz.files}
            header = json.loads(str(arrays.pop("header")))
        except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
            raise ReplayFileError(f"{path} is not a readable replay file: {error}") from error
        used, current, refs = self._check_file(path, header, arrays)
        self.store.check(used, arrays, path, header["token"], np.flatnonzero(refs[:used]))
        rng = np.random.default_rng()
        try:
            rng.bit_generator.state = header["rng"]
        except (TypeError, ValueError, KeyError) as error:
            raise ReplayFileError(f"{path} is not a usable replay file: bad RNG state ({error})") from error

        self.store.restore(used, arrays, path, header["token"])
        self.emotions[:used] = arrays["emotions"]
        self.emotions[used:] = 0
        for name in _RING:
            getattr(self, name)[...] = arrays[name]
        self.refs = refs
        self.free = arrays["free"].tolist()
        self.used, self.added = used, header["added"]
        self._current = None if current < 0 else current
        self.rng = rng

    def _check_file(self, path: Path, header: Any, arrays: dict[str, np.ndarray]
                    ) -> tuple[int, int, np.ndarray]:
        """Header and index arrays against this buffer; returns (used slots, current slot or -1, references)."""
        _check(isinstance(header, dict) and header.get("format") == FORMAT, path, "no SocialDQN replay header")
        _check(header.get("version") == VERSION, path, f"version {header.get('version')}, expected {VERSION}")
        mine = {"storage": self.storage, "capacity": self.capacity, "num_emotions": self.num_emotions,
                "frame_shape": list(self.frame_shape)}
        for key, value in mine.items():
            if header.get(key) != value:
                raise ReplayFileError(f"saved replay has {key}={header.get(key)!r}, this run uses {value!r}")
        added, used, current = header.get("added"), header.get("used"), header.get("current")
        _check(all(type(v) is int for v in (added, used, current)) and added >= 0
               and 0 <= used <= self.state_slots and -1 <= current < used, path, "bad counters")
        _check(isinstance(header.get("token"), str) and bool(_TOKEN.fullmatch(header["token"])), path, "bad token")
        shapes = {name: (self.capacity,) for name in _RING}
        shapes.update(emotions=(used, self.num_emotions))
        dtypes = {**_RING, "emotions": np.float32}
        for name, shape in shapes.items():
            array = arrays.get(name)
            _check(isinstance(array, np.ndarray) and array.dtype == dtypes[name] and array.shape == shape, path,
                   f"{name} missing or not {np.dtype(dtypes[name])} {shape}")
        free = arrays.get("free")
        _check(isinstance(free, np.ndarray) and free.dtype == np.int64 and free.ndim == 1, path, "bad free list")
        count = min(added, self.capacity)
        episode = np.array([current] if current >= 0 else [], np.int64)
        held = np.concatenate([arrays["s_slot"][:count], arrays["next_slot"][:count], episode])
        _check(bool(((held >= 0) & (held < used)).all()), path, "a transition points outside the stored states")
        refs = np.zeros(self.state_slots, np.int32)
        np.add.at(refs, held, 1)
        _check(np.array_equal(np.sort(free), np.flatnonzero(refs[:used] == 0)), path,
               "the free slots do not match the states in use")
        _check(bool(np.isfinite(arrays["rewards"][:count]).all())
               and bool(np.isin(arrays["terminated"][:count], (0.0, 1.0)).all()), path, "bad rewards or terminals")
        return used, current, refs
