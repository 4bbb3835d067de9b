"""Where a network's face labels came from, and the agent's startup note when they may not mean what a
robot's perception gives.

A network learns its emotion input in the simulator (``env.face_labels``, ``env.face_recall_camera``),
from bags (``train-offline``, each bag's ``bag_sources`` entry), or both (``train-offline --init``, whose
own ``env`` is only the preset it is evaluated with). ``train-offline`` records the whole history as
``learned_from`` in its config, carried on through every ``--init``; a run recorded before that key is
read from what it has. Plain mappings, as a checkpoint records them, so the robot's agent needs neither
the simulator nor the bag reader.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from typing import Any

from socialdqn_common.camera import NAOQI_RESOLUTIONS, size_name
from socialdqn_common.emotions import DEFAULT_FACE_LABELS, DEFAULT_FACE_RECALL_CAMERA, FACE_LABELS
from socialdqn_common.provenance import SIMULATOR, UNKNOWN, UNRECORDED

PERCEPTION = "perception"  # a bag without the simulator's ground truth (a robot's): faces as perception found them
MIXED = "mixed"  # a simulated bag whose frames were labelled by more than one rule, or partly by one not recorded
UNSOURCED = "unsourced"  # a bag of a run recorded before bag_sources: a robot's or simulated, nobody knows
# how the note describes a bag of each kind; the simulator's rules are socialdqn_common.emotions.FACE_LABELS
_DESCRIBED = {PERCEPTION: "without simulator ground truth (a robot's: faces as its perception found them)",
              "distance": "simulated, faces labelled by distance", "recall": "simulated, faces labelled by the "
              "detector's recall", UNRECORDED: "simulated, the labelling rule not recorded",
              MIXED: "simulated, labelled by several rules or partly not recorded",
              UNSOURCED: "whose source is not recorded"}
BAG_KINDS = tuple(_DESCRIBED)
# bag kinds whose faces were not, or may not have been, labelled as the robot's detector finds them
UNLIKE_THE_ROBOT = ("distance", UNRECORDED, MIXED, UNSOURCED)
# bag kinds whose faces exist where a detector finds them, which depends on their size in pixels, so on the
# size of the bag's images: perception's on a robot, the simulated detector's recall in the simulator
DETECTED = (PERCEPTION, "recall")
_SIZE = re.compile(r"[1-9][0-9]*x[1-9][0-9]*")  # what size_name writes, as bag_sources counts images
LINK = "docs/robot.md#why-640480-how-far-away-a-face-is-found"


@dataclass(frozen=True)
class LearnedFrom:
    """``simulator``: how the simulator labelled the faces the network learned from, as (face_labels,
    face_recall_camera), None if it never learned there, or UNRECORDED (an ``--init`` source recorded
    before ``learned_from``); ``bags``: the bags it was then trained on, counted per kind (BAG_KINDS);
    ``cameras``: those of a DETECTED kind counted by the size of their images (:func:`bag_camera`;
    bags read before ``bag_sources`` counted sizes are not in it)."""

    simulator: tuple[str, str] | str | None
    bags: tuple[tuple[str, int], ...] = ()
    cameras: tuple[tuple[str, int], ...] = ()

    def then_on(self, bag_sources: list[Any]) -> LearnedFrom:
        """This history, then trained on bags with these ``bag_sources`` entries."""
        counts, cameras = Counter(dict(self.bags)), Counter(dict(self.cameras))
        for source in bag_sources:
            kind = bag_kind(source)
            counts[kind] += 1
            camera = bag_camera(source) if kind in DETECTED else None
            if camera is not None:
                cameras[camera] += 1
        return LearnedFrom(self.simulator, tuple(sorted(counts.items())), tuple(sorted(cameras.items())))

    def to_dict(self) -> dict[str, Any]:
        simulator = self.simulator
        if isinstance(simulator, tuple):
            simulator = {"face_labels": simulator[0], "face_recall_camera": simulator[1]}
        return {"simulator": simulator, "bags": dict(self.bags), "cameras": dict(self.cameras)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LearnedFrom:
        if "simulator" not in data:
            raise ValueError(f"learned_from must name its simulator (a mapping, null or {UNRECORDED!r}): {data!r}")
        simulator, bags, cameras = data["simulator"], data.get("bags") or {}, data.get("cameras") or {}
        if isinstance(simulator, dict):
            simulator = _labels(simulator, "learned_from.simulator")
        elif simulator not in (None, UNRECORDED):
            raise ValueError(f"learned_from.simulator must be a mapping, null or {UNRECORDED!r}, not {simulator!r}")
        if not isinstance(bags, dict) or not all(kind in BAG_KINDS and _count(count) for kind, count in bags.items()):
            raise ValueError(f"learned_from.bags must count bags of the kinds {BAG_KINDS}, not {bags!r}")
        if not isinstance(cameras, dict) or not all(
                isinstance(size, str) and (size == MIXED or _SIZE.fullmatch(size)) and _count(count)
                for size, count in cameras.items()):
            raise ValueError(f"learned_from.cameras must count bags by image size (WIDTHxHEIGHT or {MIXED!r}), "
                             f"not {cameras!r}")
        return cls(simulator, tuple(sorted(bags.items())), tuple(sorted(cameras.items())))


def learned_from(config: dict[str, Any]) -> LearnedFrom:
    """Where a run's network learned its face labels, from its config (ValueError if that is malformed)."""
    if config.get("learned_from") is not None:
        return LearnedFrom.from_dict(_mapping(config, "learned_from"))
    bags = config.get("bags")
    if not bags:  # trained (or distilled) in the simulator
        return LearnedFrom(_labels(_mapping(config, "env"), "env"))
    if not isinstance(bags, list):
        raise ValueError(f"bags must be a list of bag folders, not {bags!r}")
    start = LearnedFrom(UNRECORDED if config.get("init") else None)  # a train-offline run from before learned_from
    sources = config.get("bag_sources")
    if not isinstance(sources, list):  # ... and from before bag_sources
        return LearnedFrom(start.simulator, ((UNSOURCED, len(bags)),))
    return start.then_on(sources)


def bag_kind(source: Any) -> str:
    """One ``bag_sources`` entry's kind of face labels (BAG_KINDS)."""
    world = source.get("world") if isinstance(source, dict) else None
    if world == SIMULATOR:
        labels = source.get("face_labels")
        rules = {rule for rule in labels if isinstance(rule, str)} if isinstance(labels, dict) else set()
        known = rules & set(FACE_LABELS) & set(_DESCRIBED)
        if not known:  # none recorded, or only refused ground truths
            return UNRECORDED
        return known.pop() if rules == known and len(known) == 1 else MIXED
    return PERCEPTION if world == UNKNOWN else UNSOURCED


def bag_camera(source: Any) -> str | None:
    """The size of one ``bag_sources`` entry's images, "WIDTHxHEIGHT"; MIXED for several; None when the
    entry counts none (read before image sizes were, or a bag without usable steps)."""
    sizes = source.get("image_sizes") if isinstance(source, dict) else None
    if not isinstance(sizes, dict):
        return None
    known = [size for size, count in sizes.items() if isinstance(size, str) and _SIZE.fullmatch(size) and _count(count)]
    if not known:
        return None
    return known[0] if len(known) == 1 else MIXED


def face_label_note(learned: LearnedFrom, expect_size: tuple[int, int] | None) -> str:
    """A warning when the emotion input may not mean on a robot what it meant in training ('' when it does).

    On a robot a face exists only where perception's detector finds it, and it finds fewer with distance and
    in smaller images; the simulator's labels either ignored that (``distance``) or followed the detector's
    recall measured in images of one camera mode (``recall``); a robot's bags carry perception's own. In the
    simulator graph the labels are the simulator's, so this is said, not refused."""
    note = _labels_note(learned, expect_size)
    camera = _camera_note(learned, expect_size)
    return f"{note}; {camera}" if note and camera else note or camera


def _labels_note(learned: LearnedFrom, expect_size: tuple[int, int] | None) -> str:
    simulator = _simulator_note(learned.simulator, expect_size)
    if not learned.bags:
        return simulator
    total = sum(count for _, count in learned.bags)
    described = (f"{total} bag{'s' * (total != 1)} ("
                 + "; ".join(f"{count} {_DESCRIBED[kind]}" for kind, count in learned.bags) + ")")
    unlike = sum(count for kind, count in learned.bags if kind in UNLIKE_THE_ROBOT)
    unlike_note = (f": in {'it' if total == 1 else f'{unlike} of them'} faces were not, or may not have been, "
                   f"labelled as the robot's detector finds them ({LINK})") if unlike else ""
    if simulator:
        return f"{simulator}; it was then fine-tuned on {described}{unlike_note}"
    if not unlike:
        return ""
    head = "was fine-tuned on" if learned.simulator is not None else "learned only from"
    return f"the network {head} {described}{unlike_note}"


def _camera_note(learned: LearnedFrom, expect_size: tuple[int, int] | None) -> str:
    """Bags whose faces were found in images of another size than the agent's: a detector finds fewer
    faces in smaller images, so there the emotion input meant something else."""
    if expect_size is None:
        return ""
    expected = size_name(*expect_size)
    other = [(size, count) for size, count in learned.cameras if size != expected]
    if not other:
        return ""
    total = sum(count for _, count in other)
    held = " and ".join(f"{count} {'of several sizes' if size == MIXED else size}" for size, count in other)
    note = (f"the network was trained on {total} bag{'s' * (total != 1)} whose faces a detector found in images "
            f"of another size than the {expected} this agent expects ({held}): a detector finds faces by their "
            f"size in pixels, so there the emotion input meant faces found at that size; fine-tune on bags "
            f"recorded at {expected}")
    simulator = learned.simulator
    recall_size = (None if not isinstance(simulator, tuple) or simulator[0] != "recall"
                   else size_name(*NAOQI_RESOLUTIONS[simulator[1]][1:]))
    (size, _), *more = other
    if not more and size != MIXED and recall_size in (None, size):
        note += f", or run the camera (and perception) at {size}"
    elif recall_size is not None and recall_size != expected:
        note += f" (no one camera size matches all it learned from: its simulator labels followed {recall_size})"
    return f"{note} ({LINK})"


def _count(value: Any) -> bool:
    return type(value) is int and value > 0


def _mapping(config: dict[str, Any], key: str) -> dict[str, Any]:
    value = config.get(key) or {}
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a mapping, not {value!r}")
    return value


def _labels(values: dict[str, Any], where: str) -> tuple[str, str]:
    labels = values.get("face_labels", DEFAULT_FACE_LABELS)
    camera = values.get("face_recall_camera", DEFAULT_FACE_RECALL_CAMERA)
    if not isinstance(labels, str) or not isinstance(camera, str) or labels not in FACE_LABELS \
            or camera not in NAOQI_RESOLUTIONS:
        raise ValueError(f"{where}: face_labels {labels!r} (one of {FACE_LABELS}), face_recall_camera {camera!r} "
                         f"(one of {tuple(NAOQI_RESOLUTIONS)})")
    return labels, camera


def _simulator_note(simulator: tuple[str, str] | str | None, expect_size: tuple[int, int] | None) -> str:
    if simulator is None:
        return ""
    if simulator == UNRECORDED:
        return ("how the simulator labelled the faces this network first learned from is not recorded: its "
                f"--init source does not say ({LINK})")
    face_labels, recall_camera = simulator
    if face_labels == "distance":
        return ("the network learned from faces labelled by SimDRLSR's distance cut (face_labels distance); on a "
                "robot perception's detector misses far faces, which then read as no face where training saw an "
                f"emotion ({LINK})")
    _, width, height = NAOQI_RESOLUTIONS[recall_camera]
    learned = (f"the network learned face labels as the detector finds faces in {width}x{height} images "
               f"(face_recall_camera {recall_camera})")
    if expect_size is None:
        return f"{learned}; image_width/image_height 0 leave unchecked that the camera gives such images"
    if tuple(expect_size) != (width, height):
        return (f"{learned}, but this agent expects {expect_size[0]}x{expect_size[1]} ones: on a robot run the "
                f"camera (and so perception) at {width}x{height} and start the agent with "
                f"-p image_width:={width} -p image_height:={height}")
    return ""
