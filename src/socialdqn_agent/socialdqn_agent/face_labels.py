"""What a run's emotion input learned from, and the agent's startup note when that may not be what a
robot's perception gives.

A network's face labels come from up to two places: its training in the simulator (``env.face_labels``,
``env.face_recall_camera``) and the bags ``train-offline`` then trained it on (``bag_sources``). A run
fine-tuned with ``--init`` carries its source's simulator labels in its ``init`` record, since its own
``env`` is the preset it was evaluated with, not what its source learned from. Plain dictionaries, as a
checkpoint records them, so the robot's agent needs neither the simulator nor the bag reader.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from socialdqn_common.camera import NAOQI_RESOLUTIONS
from socialdqn_common.emotions import DEFAULT_FACE_LABELS, DEFAULT_FACE_RECALL_CAMERA

# a bag without the simulator's ground truth (a robot's): its faces are the ones perception found
PERCEPTION = "perception"
# a simulated bag's faces labelled by SimDRLSR's distance cut, or by a rule its (older) ground truth does not
# name: neither follows what the robot's detector finds
UNLIKE_THE_ROBOT = ("distance", "unrecorded")
_SOURCES = {PERCEPTION: "with perception's face labels (no simulator ground truth)",
            "distance": "from the simulator, faces labelled by distance", "recall": "from the simulator, faces "
            "labelled by the detector's recall", "unrecorded": "from the simulator, by a rule they do not record"}


def simulator_labels(config: dict[str, Any]) -> tuple[str, str]:
    """How the simulator labelled the faces a run's network learned from: its ``--init`` source's, where it
    was fine-tuned from one, else its own ``env``'s (``face_labels``, ``face_recall_camera``)."""
    init, env = _mapping(config, "init"), _mapping(config, "env")
    source = init if "face_labels" in init else env
    return (source.get("face_labels", DEFAULT_FACE_LABELS),
            source.get("face_recall_camera", DEFAULT_FACE_RECALL_CAMERA))


def bag_labels(config: dict[str, Any]) -> dict[str, int]:
    """Bags per source of their face labels, of the bags ``train-offline`` trained the run on ({} for a
    run trained in the simulator): :data:`PERCEPTION`, or the labelling rules the simulator recorded."""
    sources = config.get("bag_sources") or []
    if not isinstance(sources, list) or not all(isinstance(source, dict) for source in sources):
        raise ValueError(f"bag_sources must be a list of mappings, not {sources!r}")
    counts: Counter[str] = Counter()
    for source in sources:
        if source.get("world") != "simulator":
            counts[PERCEPTION] += 1
        else:
            counts.update(set(source.get("face_labels") or {"unrecorded": 0}))
    if unknown := set(counts) - set(_SOURCES):
        raise ValueError(f"bag_sources name face labels {sorted(unknown)}, not one of {tuple(_SOURCES)}")
    return dict(counts)


def _mapping(config: dict[str, Any], key: str) -> dict[str, Any]:
    value = config.get(key) or {}
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a mapping, not {value!r}")
    return value


def learned_in_simulator(config: dict[str, Any]) -> bool:
    """Whether the network learned in the simulator at all: an offline run without ``--init`` knows its bags only."""
    return not config.get("bags") or bool(config.get("init"))


def face_label_note(face_labels: str, recall_camera: str, expect_size: tuple[int, int] | None,
                    bags: dict[str, int] | None = None, simulated: bool = True) -> str:
    """A warning when the emotion input may not mean on a robot what it meant in training ('' when it does).

    On a robot a face exists only where perception's detector finds it, and it finds fewer with distance and
    in smaller images; a run's simulator labels either ignored that (``distance``) or followed the detector's
    recall measured in images of one camera mode (``recall``). ``bags`` (:func:`bag_labels`) are what it was
    then trained on; ``simulated`` False: only on them. In the simulator graph the labels are the simulator's
    own, so this is said, not refused."""
    own = _simulator_note(face_labels, recall_camera, expect_size) if simulated else ""
    if not bags:
        return own
    total = sum(bags.values())
    described = f"{total} bag{'s' * (total != 1)}: " + ", ".join(
        f"{count} {_SOURCES[rule]}" for rule, count in sorted(bags.items()))
    if own:
        return f"{own}; it was then fine-tuned on {described}"
    unlike = sum(bags.get(rule, 0) for rule in UNLIKE_THE_ROBOT)
    if unlike:
        return (f"the network {'was fine-tuned' if simulated else 'learned only'} on {described}; in {unlike} of "
                "them the simulator labelled faces by distance or by an unrecorded rule, not as the robot's detector "
                "finds them (docs/robot.md#why-640480-how-far-away-a-face-is-found)")
    return ""

def _simulator_note(face_labels: str, recall_camera: str, expect_size: tuple[int, int] | None) -> str:
    if face_labels == "distance":
        return ("the network learned from faces labelled by SimDRLSR's distance cut (env.face_labels distance); on a "
                "robot perception's detector misses far faces, which then read as no face where training saw an "
                "emotion (docs/robot.md#why-640480-how-far-away-a-face-is-found)")
    _, width, height = NAOQI_RESOLUTIONS[recall_camera]
    learned = (f"the network learned face labels as the detector finds faces in {width}x{height} images "
               f"(env.face_recall_camera {recall_camera})")
    if expect_size is None:
        return f"{learned}; image_width/image_height 0 leave unchecked that the camera gives such images"
    if tuple(expect_size) != (width, height):
        return (f"{learned}, but this agent expects {expect_size[0]}x{expect_size[1]} ones: on a robot run the "
                f"camera (and so perception) at {width}x{height} and start the agent with "
                f"-p image_width:={width} -p image_height:={height}")
    return ""
