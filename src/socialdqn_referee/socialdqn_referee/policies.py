"""Another policy judged on an existing study (``socialdqn referee add-policy``).

Referees' answers are the expensive part of a study, and policies keep changing: a run trained after the
study, or one trained on other pictures, is asked for its greedy action on every scenario's own frame files
(the ones the referees saw) and added to the manifest, so ``socialdqn referee score`` judges it against the
same answers. The frames are read as the agent node reads a camera (colour images turned grey the same way)
and resized as the export resized them; answers are never touched, and the manifest is replaced atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES, one_hot
from socialdqn_common.state import FRAME_SIZE, to_network_frame

from socialdqn_referee.errors import StudyError
from socialdqn_referee.export import NUM_EMOTIONS, checkpoint_path, greedy_actions, policy_names
from socialdqn_referee.study import load_manifest, write_json_atomic

TO_GREY = {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}  # OpenCV reads colour as BGR(A); channels -> conversion


def read_frame(path: Path) -> np.ndarray:
    """One scenario frame as (height, width) uint8 grey, whatever 8-bit grey or colour image file it is."""
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise StudyError(f"{path}: not an image OpenCV can read")
    if image.dtype != np.uint8 or not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in TO_GREY)):
        raise StudyError(f"{path}: {image.dtype} image of shape {image.shape}; expected 8-bit grey or colour")
    return image if image.ndim == 2 else cv2.cvtColor(image, TO_GREY[image.shape[2]])


def scenario_state(root: Path, scenario: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The network's input for a scenario: its 8 frames resized to the state's size, and its emotion one-hot."""
    classes = CLASS_NAMES[NUM_EMOTIONS]
    if scenario["emotion"] not in classes:
        raise StudyError(f"scenario {scenario['id']}: emotion {scenario['emotion']!r} is not one of "
                         f"{', '.join(classes)}")
    frames = np.stack([to_network_frame(read_frame(root / frame), FRAME_SIZE) for frame in scenario["frames"]])
    return frames, one_hot(classes.index(scenario["emotion"]), NUM_EMOTIONS)


def add_policy(folder: Path | str, run: Path | str, name: str | None = None) -> tuple[str, dict[str, int]]:
    """Add ``run``'s greedy actions to the study in ``folder`` under ``name`` (default: the run folder's name,
    numbered if taken). Returns the name and how often it chose each action."""
    root = Path(folder).resolve()
    manifest = load_manifest(root)  # checks every scenario and that its frame files exist
    taken = manifest["policies"]
    if name is not None and (not name.strip() or name in taken):
        raise StudyError(f"policy name {name!r} is {'empty' if not name.strip() else 'already in the study'}; "
                         "choose another --name")
    runs = manifest.get("policy_runs", {})
    if not isinstance(runs, dict):  # refused before the network is asked
        raise StudyError(f"{root / 'manifest.json'}: policy_runs must be an object, not {type(runs).__name__}")
    name = name or policy_names([Path(run)], taken=taken)[0]
    states = [scenario_state(root, scenario) for scenario in manifest["scenarios"]]
    actions = greedy_actions(Path(run), states)
    for scenario, action in zip(manifest["scenarios"], actions, strict=True):
        scenario["policies"][name] = action
    manifest["policies"] = [*taken, name]
    manifest["policy_runs"] = {**runs, name: checkpoint_path(run)}
    write_json_atomic(root / "manifest.json", manifest)
    return name, {action: actions.count(action) for action in ACTIONS if action in actions}
