"""Offline dataset: transitions rebuilt from recorded bags, cross-checked against the raw topics.

Each ``/socialdqn/transitions`` record references its 8 + 8 frames by camera header stamp. A
record is used only if every frame is on the camera topic and decodes, the stored labels match
what perception published for those frames, the emotion is their majority, and the events agree
with the bridge's action status. The reward is recomputed from the events with the training
config's table (the one :mod:`socialdqn_common.reward`), and differences from the recorded one counted.
"""

from __future__ import annotations

import contextlib
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hri_perception.expressions import UnknownExpression, label_for
from hri_perception.images import ImageError, image_to_gray
from rosbags.highlevel import AnyReader
from socialdqn_common import topics
from socialdqn_common.actions import ACTIONS
from socialdqn_common.camera import size_name
from socialdqn_common.emotions import CLASS_NAMES, majority_class
from socialdqn_common.messages import bag_record
from socialdqn_common.provenance import INVALID, SIMULATOR, UNKNOWN, UNRECORDED
from socialdqn_common.records import ActionStatus, FrameSignals, GroundTruth, RecordError, time_ns
from socialdqn_common.reward import RewardTable, action_reward, is_terminal, timeout_penalty
from socialdqn_common.state import FRAME_SIZE, frame_spacing_s, to_network_frame
from tqdm import tqdm

from socialdqn_data.bag import BagError, cdr_stamp_ns, decode_cdr, open_bag, topic_messages, typestore

# drop reasons that mean the recorder fell behind (a message the agent got never reached the bag),
# not that the recorded data contradict each other
CAMERA_FRAME_MISSING = "camera frame missing"
FRAME_SIGNALS_MISSING = "frame signals missing"
REPEATED = "the same transition in an earlier bag (or given twice)"
RECORDER_MISSES = frozenset({CAMERA_FRAME_MISSING, FRAME_SIGNALS_MISSING})


@dataclass
class Step:
    bag: str
    run: str
    episode: int
    step: int
    state: tuple[int, ...]
    state_labels: list[str]
    state_emotion: int
    action: int
    hand_touch: bool
    eye_gaze: bool
    action_id: str
    reward: float
    recorded_reward: float
    terminated: bool
    truncated: bool
    next_state: tuple[int, ...]
    next_labels: list[str]
    next_emotion: int


@dataclass
class BagSource:
    """Which domain a bag's frames came from. A simulated session records the simulator's ground truth,
    which names the image style that drew each frame and the rule that labelled its face (in the
    sim_human node, ``recall`` follows its own camera mode, the size of the bag's images). A bag with
    none is a robot's, or one recorded without that topic: its domain is unknown. The size of the
    images its steps use is counted either way: a detector, the robot's or the simulated ``recall``
    rule, finds faces by their size in pixels, so the labels hold for images of that size."""

    bag: str
    world: str  # SIMULATOR or UNKNOWN
    camera_styles: dict[str, int] = field(default_factory=dict)  # simulator: frames per image style
    face_labels: dict[str, int] = field(default_factory=dict)  # simulator: frames per face-labelling rule
    image_sizes: dict[str, int] = field(default_factory=dict)  # the steps' camera images per "WIDTHxHEIGHT"
    frame_interval_s: float | None = None  # the median spacing of its kept states' frames (None: no step kept)
    steps: int = 0  # the transitions it gave (a bag whose steps were all dropped taught nothing)

    def describe(self) -> str:
        images = f", images {' + '.join(sorted(self.image_sizes))}" if self.image_sizes else ""
        if self.world == UNKNOWN:
            return f"no simulator ground truth (a robot's camera?{images})"
        return (f"the simulator (style {' + '.join(sorted(self.camera_styles))}, "
                f"face labels {' + '.join(sorted(self.face_labels))}{images})")


@dataclass
class DatasetReport:
    bags: list[str]
    sources: list[BagSource] = field(default_factory=list)  # one per bag, in the order given
    records: int = 0
    used: int = 0
    episodes: int = 0
    dropped: Counter = field(default_factory=Counter)
    reward_differs: int = 0
    actions: Counter = field(default_factory=Counter)
    without_status: int = 0
    bad_images: int = 0  # camera messages that could not be decoded (transitions needing them are dropped)

    def to_dict(self) -> dict[str, Any]:
        return {"bags": self.bags, "records": self.records, "used": self.used, "episodes": self.episodes,
                "dropped": dict(self.dropped), "reward_differs_from_recorded": self.reward_differs,
                "actions": dict(self.actions), "without_action_status": self.without_status,
                "bad_images": self.bad_images, "sources": [asdict(source) for source in self.sources]}

    def summary(self) -> str:
        dropped = ", ".join(f"{n} {why}" for why, n in self.dropped.items()) or "none"
        return (f"{self.used} of {self.records} transitions from {len(self.bags)} bag(s) in {self.episodes} "
                f"episode chains; dropped: {dropped}; reward recomputed differently for {self.reward_differs}"
                + (f"; {self.bad_images} undecodable camera messages" if self.bad_images else "")
                + "".join(f"; {Path(source.bag).name}: {source.describe()}" for source in self.sources))


class _BagScan:
    """One pass over a bag's small topics: transition records, action statuses, frame signals and the
    simulator's ground truth (only which style drew and which rule labelled the frames is kept).

    The camera is read in a second pass (:func:`_camera_frames`); every pass iterates the whole
    bag, so everything else is gathered in this one.
    """

    def __init__(self, reader: AnyReader) -> None:
        self.transitions: list[Any] = []
        self.statuses: dict[str, ActionStatus] = {}
        self.camera_topic = topics.CAMERA
        small_topics = {topics.TRANSITIONS, topics.ACTION_STATUS, topics.FRAME_SIGNALS, topics.SIM_GROUND_TRUTH}
        self.has_signals = any(c.topic == topics.FRAME_SIGNALS for c in reader.connections)
        self.styles: Counter[str] = Counter()  # every ground truth message counts once, refused ones too
        self.face_labels: Counter[str] = Counter()
        signals: dict[int, FrameSignals] = {}
        for connection, raw in topic_messages(reader, small_topics):
            message = decode_cdr(reader.typestore, raw, connection.msgtype)
            if connection.topic == topics.TRANSITIONS:
                self.transitions.append(message)
                self.camera_topic = message.camera_topic
                continue
            if connection.topic == topics.SIM_GROUND_TRUTH:
                self._count_truth(message, connection.msgtype)
                continue
            try:  # typed, or JSON in bags recorded before the typed topics
                if connection.topic == topics.FRAME_SIGNALS:
                    record = bag_record(FrameSignals, message, connection.msgtype)
                    signals[record.stamp_ns] = record
                else:
                    status = bag_record(ActionStatus, message, connection.msgtype)
                    if status.state == "finished":
                        self.statuses[status.id] = status
            except RecordError:  # skipped, as the agent skipped it (the frame got the empty label)
                continue
        wanted = {time_ns(s) for m in self.transitions for ref in (m.state, m.next_state) for s in ref.stamps}
        self.signalled = wanted & signals.keys()  # referenced frames whose signals the recorder got
        self.labels: dict[int, str] = {}
        for stamp in self.signalled:
            with contextlib.suppress(UnknownExpression):
                self.labels[stamp] = label_for(signals[stamp].expression)

    def _count_truth(self, message: Any, msgtype: str) -> None:
        """One ground truth message: a frame the simulator drew, counted by style and labelling rule."""
        try:
            truth = bag_record(GroundTruth, message, msgtype)
        except RecordError:
            self.styles[INVALID] += 1
            self.face_labels[INVALID] += 1
            return
        self.styles[truth.camera_style or UNRECORDED] += 1
        self.face_labels[truth.face_labels or UNRECORDED] += 1


def _check(message: Any, scan: _BagScan, classes: tuple[str, ...], rewards: RewardTable, bag: str
           ) -> tuple[Step | None, str]:
    """One transition record -> a Step, or the reason it cannot be used."""
    if list(message.emotion_classes) != list(classes):
        return None, "emotion classes differ from the config"
    if message.action not in ACTIONS or ACTIONS.index(message.action) != message.action_index:
        return None, "unknown action"
    states = []
    unconfirmed = False  # a label whose frame signals the recorder never got: reported last (see below)
    for ref in (message.state, message.next_state):
        stamps = tuple(time_ns(s) for s in ref.stamps)
        labels = list(ref.labels)
        if len(stamps) != 8 or len(labels) != 8:
            return None, "state is not 8 frames"
        # the empty label is a frame the agent had no signals for (perception published none, or the
        # agent never received them); any other label must be what perception published for that frame.
        # Signals the recorder never got (it fell behind under load) cannot confirm a label: that is
        # told apart from a label the recorded signals contradict
        if scan.has_signals:
            labelled = [(s, label) for s, label in zip(stamps, labels, strict=True) if label]
            if any(s in scan.signalled and scan.labels.get(s, "") != label for s, label in labelled):
                return None, "labels disagree with frame signals"
            unconfirmed |= any(s not in scan.signalled for s, _ in labelled)
        if majority_class(labels, len(classes)) != ref.emotion:
            return None, "emotion is not the labels' majority"
        states.append((stamps, labels, int(ref.emotion)))
    hand_touch, eye_gaze = bool(message.hand_touch), bool(message.eye_gaze)
    action_id = getattr(message, "action_id", "")  # absent in bags recorded before it existed
    status = scan.statuses.get(action_id)
    if status is not None and (status.hand_touch, status.eye_gaze, status.command) != (
            hand_touch, eye_gaze, message.action):
        return None, "events disagree with the action status"
    if message.terminated != is_terminal(message.action, hand_touch) or (message.terminated and message.truncated):
        return None, "done flags disagree with the events"
    if unconfirmed:  # after every other check, so a missed message never hides an inconsistency
        return None, FRAME_SIGNALS_MISSING
    reward = action_reward(rewards, message.action, hand_touch, eye_gaze) + timeout_penalty(
        rewards, bool(message.truncated), bool(message.terminated))
    run = getattr(message, "run", "")  # absent in bags recorded before it existed
    return Step(bag, run, int(message.episode), int(message.step), states[0][0], states[0][1], states[0][2],
                int(message.action_index), hand_touch, eye_gaze, action_id, reward, float(message.reward),
                bool(message.terminated), bool(message.truncated), states[1][0], states[1][1], states[1][2]), ""


def _camera_frames(reader: AnyReader, camera_topic: str, wanted: set[int], frame_size: int | None,
                   report: DatasetReport) -> tuple[dict[int, np.ndarray], dict[int, str]]:
    """Pass 2: the referenced camera images, as network frames (``frame_size`` None: grey, as recorded),
    and each one's size as recorded (:func:`~socialdqn_common.camera.size_name`)."""
    frames: dict[int, np.ndarray] = {}
    sizes: dict[int, str] = {}
    for connection, raw in topic_messages(reader, (camera_topic,)):
        if len(raw) < 12:  # not a serialised image (no header stamp)
            report.bad_images += 1
            continue
        stamp = cdr_stamp_ns(raw)  # an encapsulation ROS 2 does not write refuses the bag, by name
        if stamp in wanted and stamp not in frames:
            try:
                gray = image_to_gray(decode_cdr(reader.typestore, raw, connection.msgtype))
                frames[stamp] = gray if frame_size is None else to_network_frame(gray, frame_size)
                sizes[stamp] = size_name(gray.shape[1], gray.shape[0])
            except ImageError:
                report.bad_images += 1
    return frames, sizes


def _without_repeats(steps: list[Step], report: DatasetReport) -> list[Step]:
    """The steps, each transition once: a bag given twice, or a bag beside its bag-recover copy, would
    weigh its steps double in every sample."""
    seen: set[tuple] = set()
    kept = []
    for step in steps:
        key = (step.run, step.episode, step.step, step.action_id, step.state, step.next_state)
        if key in seen:
            report.dropped[REPEATED] += 1
        else:
            seen.add(key)
            kept.append(step)
    return kept


def load_steps(bags: list[Path], num_emotions: int, rewards: RewardTable, frame_size: int | None = FRAME_SIZE,
               progress: bool = True) -> tuple[list[Step], dict[int, np.ndarray], DatasetReport]:
    """All usable steps of the bags (sorted into episodes) and the frames they reference (network
    frames of ``frame_size``, or the recorded grey images when it is None)."""
    classes = CLASS_NAMES[num_emotions]
    report = DatasetReport([str(b) for b in bags])
    steps: list[Step] = []
    frames: dict[int, np.ndarray] = {}
    store = typestore()
    for bag in tqdm(bags, desc="reading bags", unit="bag", disable=not progress):
        if not (Path(bag) / "metadata.yaml").is_file():
            raise BagError(f"{bag}: not a bag folder with metadata.yaml (recover a killed recording with "
                           f"`socialdqn bag-recover {bag}`)")
        with open_bag(bag, store) as reader:
            scan = _BagScan(reader)
            report.records += len(scan.transitions)
            candidates = []
            for message in scan.transitions:
                step, why = _check(message, scan, classes, rewards, str(bag))
                if step is None:
                    report.dropped[why] += 1
                else:
                    candidates.append(step)
                    report.without_status += step.action_id not in scan.statuses
            wanted = {s for step in candidates for s in (*step.state, *step.next_state)}
            bag_frames, sizes = _camera_frames(reader, scan.camera_topic, wanted, frame_size, report)
        used: set[int] = set()
        kept = [step for step in candidates if all(s in bag_frames for s in (*step.state, *step.next_state))]
        if len(kept) < len(candidates):
            report.dropped[CAMERA_FRAME_MISSING] += len(candidates) - len(kept)
        for step in kept:
            used.update((*step.state, *step.next_state))
        steps.extend(kept)
        spacing = round(float(np.median([frame_spacing_s(step.state) for step in kept])), 3) if kept else None
        report.sources.append(BagSource(str(bag), SIMULATOR if scan.styles else UNKNOWN, dict(scan.styles),
                                        dict(scan.face_labels), dict(Counter(sizes[s] for s in used)), spacing,
                                        len(kept)))
        frames.update(bag_frames)
    steps.sort(key=lambda s: (s.bag, s.run, s.episode, s.step))
    steps = _without_repeats(steps, report)
    report.used = len(steps)
    report.reward_differs = sum(abs(s.reward - s.recorded_reward) > 1e-6 for s in steps)
    report.actions = Counter(ACTIONS[s.action] for s in steps)
    return steps, frames, report
