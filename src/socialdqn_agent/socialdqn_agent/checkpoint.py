"""Checkpoints: written atomically, validated on load so a wrong file fails with a clear reason."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from socialdqn_agent.network import FRAME_SIZE, FRAMES, build_network

FORMAT = "socialdqn-checkpoint"
VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"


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


def network_meta(social: bool, num_emotions: int) -> dict[str, Any]:
    return {"social": social, "num_emotions": num_emotions, "frames": FRAMES, "frame_size": FRAME_SIZE}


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
        data = torch.load(path, map_location=device, weights_only=False)
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        raise CheckpointError(f"{path} is not a readable checkpoint: {error}") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a SocialDQN checkpoint (missing format tag)")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{path} has checkpoint version {data.get('version')}, expected {VERSION}")
    return data


def load_network(path: str | Path, device: str = "cpu", expect_emotions: int | None = None):
    """The online network of a checkpoint file, in eval mode, checked against the expected input."""
    return network_from_checkpoint(load_checkpoint(path, device), device, expect_emotions)


def network_from_checkpoint(data: dict[str, Any], device: str = "cpu", expect_emotions: int | None = None):
    """The online network of already loaded checkpoint data (see :func:`load_network`)."""
    meta = data["network"]
    if (meta.get("frames"), meta.get("frame_size")) != (FRAMES, FRAME_SIZE):
        raise CheckpointError(f"checkpoint expects {meta.get('frames')}x{meta.get('frame_size')} input, "
                              f"this build uses {FRAMES}x{FRAME_SIZE}")
    if expect_emotions is not None and meta["num_emotions"] != expect_emotions:
        raise CheckpointError(f"checkpoint has {meta['num_emotions']} emotion classes, expected {expect_emotions}")
    network = build_network(bool(meta["social"]), int(meta["num_emotions"]))
    try:
        network.load_state_dict(data["model"])
    except RuntimeError as error:
        raise CheckpointError(f"checkpoint weights do not match the network: {error}") from error
    network.to(device).eval()
    return network, meta
