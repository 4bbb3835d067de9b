"""Checkpoints: written atomically, validated on load so a wrong file fails with a clear reason.

A checkpoint holds only tensors and plain values (dicts, lists, tuples, numbers, strings), so it is
loaded with ``torch.load(weights_only=True)``: a file that would run code when unpickled, or that
holds any other object, is refused instead of executed. Checkpoints written before that rule kept
numpy's RNG key as a uint32 array; rebuilding a numpy array runs no code, so that one type (and
nothing else) is allowed too, and older runs still evaluate and resume.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch
from socialdqn_common.state import FRAME_SIZE, FRAMES, PREPROCESSING

from socialdqn_agent.network import build_network

FORMAT = "socialdqn-checkpoint"
VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"
# numpy's uint32 arrays, as older checkpoints hold them: the only globals beyond torch's own safe set
_NUMPY_ARRAY = [np.ndarray, np.dtype, np._core.multiarray._reconstruct, type(np.dtype(np.uint32))]
# how torch's weights-only unpickler names what it refused: a global (a function or class), or a type to build
_FORBIDDEN = re.compile(r"GLOBAL (\S+)|got <class '([^']+)'>")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used here, with the reason."""


def atomic_torch_save(obj: Any, path: Path) -> None:
    """Write to a temporary file in the same folder, fsync, then rename over the target."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as handle:
        torch.save(obj, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


# what the checkpoints that record no preprocessing (all written before the header named it) used:
# to_network_frame's first one (keep this name if PREPROCESSING ever changes)
UNRECORDED_PREPROCESSING = "grey-area-320x240-bilinear-198"


def network_meta(social: bool, num_emotions: int) -> dict[str, Any]:
    """The network's header: its kind and the input it expects, down to how camera frames become that input."""
    return {"social": social, "num_emotions": num_emotions, "frames": FRAMES, "frame_size": FRAME_SIZE,
            "preprocessing": PREPROCESSING}


def numpy_rng_state() -> list[Any]:
    """numpy's global RNG state as plain values (its key array as a list), which weights-only loading accepts."""
    name, key, position, has_gauss, gauss = np.random.get_state()
    return [name, key.tolist(), position, has_gauss, gauss]


def set_numpy_rng_state(state: list[Any]) -> None:
    """The inverse of :func:`numpy_rng_state`."""
    name, key, position, has_gauss, gauss = state
    np.random.set_state((name, np.asarray(key, np.uint32), position, has_gauss, gauss))


def save_checkpoint(path: Path, *, model_state: dict, meta: dict[str, Any], **extra: Any) -> None:
    atomic_torch_save({"format": FORMAT, "version": VERSION, "network": meta, "model": model_state, **extra}, path)


def resolve_checkpoint(run_or_checkpoint: str | Path) -> Path:
    """A run folder (or ``runs/latest``) or a checkpoint file -> the checkpoint file."""
    path = Path(run_or_checkpoint)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    return path


def load_checkpoint(path: str | Path, device: str = "cpu") -> dict[str, Any]:
    path = resolve_checkpoint(path)
    try:
        with torch.serialization.safe_globals(_NUMPY_ARRAY):
            data = torch.load(path, map_location=device, weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        forbidden = _FORBIDDEN.search(str(error)) if isinstance(error, pickle.UnpicklingError) else None
        if forbidden:
            raise CheckpointError(f"{path} is refused: it holds {forbidden.group(1) or forbidden.group(2)}, not "
                                  f"only tensors and plain values (checkpoints are never loaded with code)"
                                  ) from None
        raise CheckpointError(f"{path} is not a readable checkpoint: {error}") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a SocialDQN checkpoint (missing format tag)")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{path} has checkpoint version {data.get('version')}, expected {VERSION}")
    return data


def recorded_config(data: dict[str, Any], source: str) -> dict[str, Any]:
    """The training config a loaded checkpoint records (``source`` names it in the error): what the world
    and the observations were, which its network's inputs mean."""
    config = data.get("config")
    if not isinstance(config, dict):
        raise CheckpointError(f"{source} records no training config, so what its network's inputs mean is unknown")
    return config


def file_sha256(path: Path) -> str:
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def load_recorded(run_or_checkpoint: str | Path, option: str, device: str = "cpu") -> tuple[dict[str, Any],
                                                                                          dict[str, str]]:
    """A checkpoint another run starts from (``option`` names the flag in errors), and its record: the file's
    absolute path and sha256. Refused if a run still writing checkpoints replaced it while it was read."""
    path = resolve_checkpoint(run_or_checkpoint).resolve()
    digest = file_sha256(path)
    data = load_checkpoint(path, device)
    if file_sha256(path) != digest:
        raise CheckpointError(f"{option} {path} changed while it was read; try again")
    return data, {"checkpoint": str(path), "sha256": digest}


def load_network(path: str | Path, device: str = "cpu", expect_emotions: int | None = None):
    """The online network of a checkpoint file, in eval mode, checked against the expected input."""
    return network_from_checkpoint(load_checkpoint(path, device), device, expect_emotions)


def network_header(data: dict[str, Any]) -> dict[str, Any]:
    """A loaded checkpoint's network header (:func:`network_meta`), refused if it has none or no weights, or
    if its network expects another input than this build gives: another frame shape or preprocessing. Every
    loader and every resume reads it, so a network is never fed, or trained on, frames it did not learn from."""
    meta = data.get("network")
    if not isinstance(meta, dict) or not {"social", "num_emotions"} <= meta.keys() \
            or not isinstance(data.get("model"), dict):
        raise CheckpointError("the checkpoint has no network header or no weights")
    if (meta.get("frames"), meta.get("frame_size")) != (FRAMES, FRAME_SIZE):
        raise CheckpointError(f"checkpoint expects {meta.get('frames')}x{meta.get('frame_size')} input, "
                              f"this build uses {FRAMES}x{FRAME_SIZE}")
    preprocessing = meta.get("preprocessing", UNRECORDED_PREPROCESSING)
    if preprocessing != PREPROCESSING:
        raise CheckpointError(f"checkpoint's network learned from frames preprocessed as {preprocessing!r}; "
                              f"this build computes {PREPROCESSING!r} from camera frames")
    return meta


def network_from_checkpoint(data: dict[str, Any], device: str = "cpu", expect_emotions: int | None = None):
    """The online network of already loaded checkpoint data (see :func:`load_network`)."""
    meta = network_header(data)
    if expect_emotions is not None and meta["num_emotions"] != expect_emotions:
        raise CheckpointError(f"checkpoint has {meta['num_emotions']} emotion classes, expected {expect_emotions}")
    network = build_network(bool(meta["social"]), int(meta["num_emotions"]))
    try:
        network.load_state_dict(data["model"])
    except RuntimeError as error:
        raise CheckpointError(f"checkpoint weights do not match the network: {error}") from error
    network.to(device).eval()
    return network, meta
