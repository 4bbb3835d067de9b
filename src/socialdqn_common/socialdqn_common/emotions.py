"""Emotion labels: per-frame Ekman labels, their groupings into 2, 4 or 8 classes, and the majority.

The 4-class grouping is the reference one (``docs/reference-implementation.md`` §1): positive = happiness
(enjoyment) and surprise; negative = anger, disgust, fear, sadness; neutral = neutral and unknown.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

import numpy as np

NO_FACE = "no_face"

# How training labelled a face turned to the robot (a run's ``env.face_labels``): "distance", SimDRLSR's cut at a
# distance; "recall", as often as the robot's detector finds such a face on images of the camera mode
# ``env.face_recall_camera``. A run that names neither used the defaults.
FACE_LABELS = ("distance", "recall")
DEFAULT_FACE_LABELS = "distance"
DEFAULT_FACE_RECALL_CAMERA = "vga"

CLASS_NAMES: dict[int, tuple[str, ...]] = {
    2: (NO_FACE, "face"),
    4: (NO_FACE, "neutral", "positive", "negative"),
    8: (NO_FACE, "neutral", "happiness", "surprise", "anger", "disgust", "fear", "sadness"),
}

# Ekman (and detector) label -> class name, per grouping. Labels missing here are unknown and dropped.
_EKMAN_TO_4 = {
    "neutral": "neutral", "unknown": "neutral", "contempt": "neutral",
    "enjoyment": "positive", "happiness": "positive", "happy": "positive", "surprise": "positive",
    "surprised": "positive", "positive": "positive",
    "anger": "negative", "angry": "negative", "disgust": "negative", "fear": "negative",
    "sadness": "negative", "sad": "negative", "negative": "negative",
}
_EKMAN_TO_8 = {
    "neutral": "neutral", "unknown": "neutral", "contempt": "neutral",
    "enjoyment": "happiness", "happiness": "happiness", "happy": "happiness", "positive": "happiness",
    "surprise": "surprise", "surprised": "surprise", "anger": "anger", "angry": "anger",
    "disgust": "disgust", "fear": "fear", "sadness": "sadness", "sad": "sadness", "negative": "sadness",
}
_GROUPING = {
    2: {**{label: "face" for label in _EKMAN_TO_4}, NO_FACE: NO_FACE},
    4: {**_EKMAN_TO_4, NO_FACE: NO_FACE},
    8: {**_EKMAN_TO_8, NO_FACE: NO_FACE},
}

# What the simulated face shows for each SimDRLSR emotion group (HumanAgentsManagement.cs).
GROUP_TO_EKMAN = {"neutral": "neutral", "positive": "enjoyment", "negative": "sadness"}
EKMAN_NAMES = ("neutral", "anger", "contempt", "disgust", "enjoyment", "fear", "sadness", "surprise")


def override_group(name: str) -> str:
    """SimDRLSR's ``setEmotionToHumans``: a group name or a lowercase Ekman name -> the group.

    As in the simulator, Ekman names outside its three groups (anger, fear, ...) fall back to
    neutral. Names that are neither raise, so a typo cannot silently become neutral.
    """
    key = name.strip().lower()
    if key in GROUP_TO_EKMAN:
        return key
    if key in EKMAN_NAMES:
        return {"enjoyment": "positive", "sadness": "negative"}.get(key, "neutral")
    raise ValueError(f"emotion_override must be a group {tuple(GROUP_TO_EKMAN)} or an Ekman name {EKMAN_NAMES}, "
                     f"not {name!r}")


def group_label(label: str, num_classes: int = 4) -> str | None:
    """The class name for one per-frame label, or None for a label this grouping does not know."""
    return _GROUPING[num_classes].get(label.strip().lower())


def majority_class(labels: Iterable[str], num_classes: int = 4) -> int:
    """Index of the majority class of per-frame labels; unknown labels are dropped, none -> no_face.

    Ties go to the class seen first among the frames (``Counter.most_common`` keeps first-seen order).
    """
    grouped = [g for g in (group_label(label, num_classes) for label in labels) if g is not None]
    if not grouped:
        return 0
    name = Counter(grouped).most_common(1)[0][0]
    return CLASS_NAMES[num_classes].index(name)


def one_hot(index: int, num_classes: int = 4) -> np.ndarray:
    vector = np.zeros(num_classes, dtype=np.float32)
    vector[index] = 1.0
    return vector
