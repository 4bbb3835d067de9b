"""The socialdqn_agent node as an OS process, driven by this test as bridge, camera and perception.

The agent's core picks its log level at run time (a warning for stale input, an error for a network
that gives non-finite Q-values); rclpy refuses a severity change at one call site with an exception
that would end the node inside its callback. Here the real process logs both, in that order, and
must keep acting.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest
import torch
from graph import NodeProcess, readme_commands, ros_env, wait_for, with_params
from ros_probe import RosProbe
from sensor_msgs.msg import Image
from socialdqn_agent.agent_node import SHUTDOWN_ACK_S, ActingConfig, acting_interval
from socialdqn_agent.checkpoint import load_checkpoint, save_checkpoint
from socialdqn_agent.face_labels import LINK, LearnedFrom, bag_camera, bag_kind, face_label_note, learned_from
from socialdqn_agent.presets import ConfigError
from socialdqn_common import qos, topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest, FrameSignals, StepRecord, split_ns
from socialdqn_msgs import msg as wire

DOMAIN = 10 + os.getpid() % 15
S = 1_000_000_000
FRAME_S = 0.1  # frame spacing the agent is started with, to keep the test short


def nan_checkpoint(source: Path, target: Path) -> Path:
    """The session's real checkpoint with every weight NaN: the network then gives non-finite Q-values."""
    data = load_checkpoint(source)
    model = {name: torch.full_like(value, float("nan")) if value.is_floating_point() else value
             for name, value in data["model"].items()}
    save_checkpoint(target, model_state=model, meta=data["network"], config=data["config"])
    return target


class FakeRobot(RosProbe):
    """Bridge, camera and perception in one probe: answers the agent's commands as the bridge would."""

    def __init__(self) -> None:
        super().__init__("agent_node_test", DOMAIN)
        self.status_pub = self.node.create_publisher(wire.ActionStatus, topics.ACTION_STATUS, 100)
        self.image_pub = self.node.create_publisher(Image, topics.CAMERA, 20)
        self.signals_pub = self.node.create_publisher(wire.FrameSignals, topics.FRAME_SIGNALS, 100)
        self.episodes = self.collect(wire.EpisodeRequest, topics.EPISODE, qos.agent_output())
        self.actions = self.collect(wire.ActionCommand, topics.ACTION, qos.agent_output())
        self.steps = self.collect(wire.Transition, topics.STEP, qos.agent_output())
        self.now = 1000 * S
        self.answered = 0

    def answer(self, command: str, request: str, *states: str) -> None:
        self.answered += 1
        for state in states:
            self.status_pub.publish(to_message(ActionStatus(
                id=f"bridge-{self.answered}", command=command, state=state, stamp_ns=self.now,
                request=request)))

    def frames(self, count: int) -> None:
        """``count`` camera frames, each with its face signals, ``FRAME_S`` apart."""
        for _ in range(count):
            self.now += round(FRAME_S * S)
            image = Image(height=240, width=320, encoding="mono8", step=320, data=bytes(320 * 240))
            image.header.stamp.sec, image.header.stamp.nanosec = split_ns(self.now)
            self.image_pub.publish(image)
            self.signals_pub.publish(to_message(FrameSignals(stamp_ns=self.now, face_id="f1", expression="happy")))
            self.spin(0.02)

    def episode(self, index: int) -> EpisodeRequest:
        self.until(lambda: len(self.episodes) > index, f"episode request {index + 1}")
        return from_message(EpisodeRequest, self.episodes[index])

    def action(self, index: int) -> ActionCommand:
        self.until(lambda: len(self.actions) > index, f"action {index + 1}")
        return from_message(ActionCommand, self.actions[index])


@pytest.fixture
def robot() -> FakeRobot:
    probe = FakeRobot()
    yield probe
    probe.close()


def test_agent_survives_a_warning_then_an_error_and_keeps_acting(tmp_path: Path, checkpoint: Path,
                                                                 robot: FakeRobot) -> None:
    bad = nan_checkpoint(checkpoint, tmp_path / "nan.pt")
    argv = with_params(readme_commands()["socialdqn_agent"], checkpoint=bad, use_sim_time="false",
                       frame_interval_s=FRAME_S, stale_timeout_s=1.0, reset_timeout_s=30.0)
    agent = NodeProcess("socialdqn_agent", argv, ros_env(DOMAIN, tmp_path / "roslog"), tmp_path)
    try:
        first = robot.episode(0)
        robot.answer("reset", first.request, "finished")  # then no frames: stale input, a warning
        stale_wait = robot.action(0)
        assert stale_wait.action == "wait" and "stale input" in agent.text()
        robot.answer("wait", stale_wait.id, "started", "finished")
        second = robot.episode(1)
        robot.answer("reset", second.request, "finished")
        robot.frames(8)  # a full state: the NaN network's Q-values are refused, an error
        fallback = robot.action(1)
        assert fallback.action == "wait"
        robot.until(lambda: "non-finite Q-values from the network" in agent.text(), "the error line", 10)
        robot.answer("wait", fallback.id, "started", "finished")
        robot.frames(8)  # the step is reported and the next action chosen: the node lives on
        (message,) = robot.until(lambda: robot.steps, "step 1")
        step = from_message(StepRecord, message)
        assert (message.camera_topic, message.action_index) == (topics.CAMERA, 0)  # wait
        assert (step.step, step.action, step.fallback, step.action_id) == (1, "wait", "non-finite Q-values",
                                                                           "bridge-4")
        assert robot.action(2).id not in {stale_wait.id, fallback.id}
        assert agent.process.poll() is None
    finally:
        code = agent.stop()
    log = agent.text()
    assert "Logger severity cannot be changed" not in log and "Traceback" not in log, log
    # the checkpoint learned from frames 1 s apart, and the faster spacing asked for is said at startup
    assert f"frame_interval_s {FRAME_S:g} s, but the network learned from frames 1 s apart" in log, log
    # and that its faces were labelled by the distance cut (the fast preset's), which a robot's detector does not follow
    assert "faces labelled by SimDRLSR's distance cut" in log, log
    assert "stopping before every subscriber of" not in log, log  # the probe acknowledged every output in time
    assert code == 0, log


def test_the_agent_waits_for_its_last_outputs_to_be_acknowledged_and_says_when_they_were_not(
        tmp_path: Path, checkpoint: Path, robot: FakeRobot) -> None:
    """A reliable subscriber stopped with SIGSTOP never acknowledges the request the agent publishes
    next, so the agent's stop waits all of SHUTDOWN_ACK_S for it, then says so, and still exits cleanly."""
    env = ros_env(DOMAIN, tmp_path / "roslog")
    listener = NodeProcess("episode_listener", [sys.executable, str(Path(__file__).parent / "episode_listener.py")],
                           env, tmp_path)
    argv = with_params(readme_commands()["socialdqn_agent"], checkpoint=checkpoint, use_sim_time="false",
                       reset_timeout_s=1.0)  # no bridge answers: the reset is requested again each second
    agent = NodeProcess("socialdqn_agent", argv, env, tmp_path)
    try:
        wait_for(lambda: "request " in listener.text(), 30, "the listener's first episode request")
        listener.process.send_signal(signal.SIGSTOP)
        seen = len(robot.episodes)
        robot.until(lambda: len(robot.episodes) > seen + 1, "two requests published while the listener is stopped",
                    10)
    finally:
        stopping = time.monotonic()
        code = agent.stop()
        waited = time.monotonic() - stopping
        listener.process.send_signal(signal.SIGCONT)
        listener.stop()
    log = agent.text()
    assert f"waiting up to {SHUTDOWN_ACK_S:g} s for subscribers to acknowledge the last outputs" in log, log
    assert f"stopping before every subscriber of {topics.EPISODE} acknowledged its last messages" in log, log
    assert waited >= SHUTDOWN_ACK_S, (waited, log)
    assert code == 0, log


def test_the_frame_spacing_is_the_checkpoints_unless_another_is_asked_for_and_said() -> None:
    assert acting_interval(0.0, 0.5) == (0.5, "")  # the parameter's default: what the network learned from
    assert acting_interval(0.5, 0.5) == (0.5, "")
    interval, warning = acting_interval(0.125, 1.0)
    assert interval == 0.125 and "0.125 s" in warning and "1 s apart" in warning
    with pytest.raises(ValueError, match="frame_interval_s must be >= 0"):
        acting_interval(-1.0, 1.0)


def test_the_acting_config_reads_the_runs_frame_spacing_and_refuses_a_bad_one() -> None:
    run = {"social": True, "env": {"num_emotion_classes": 4, "max_steps": 25, "frame_interval_s": 0.25}}
    assert ActingConfig.from_mapping(run).frame_interval_s == 0.25
    del run["env"]["frame_interval_s"]  # a config that names none: SimDRLSR's 1 s, as every such run captured
    assert ActingConfig.from_mapping(run).frame_interval_s == 1.0
    for bad in (0.0, -1.0, float("nan")):
        run["env"]["frame_interval_s"] = bad
        with pytest.raises(ConfigError, match="frame_interval_s"):
            ActingConfig.from_mapping(run)


def test_the_acting_config_reads_how_the_run_labelled_faces_and_refuses_an_unknown_way() -> None:
    run = {"social": True, "env": {"num_emotion_classes": 4, "max_steps": 25}}
    acting = ActingConfig.from_mapping(run)  # a run that names neither: SimDRLSR's distance cut
    assert acting.learned_from == LearnedFrom(("distance", "vga"))
    run["env"].update(face_labels="recall", face_recall_camera="qvga")
    assert ActingConfig.from_mapping(run).learned_from == LearnedFrom(("recall", "qvga"))
    for bad in ({"face_labels": "cut"}, {"face_recall_camera": "hd"}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            ActingConfig.from_mapping({**run, "env": {**run["env"], **bad}})


def test_the_agent_says_when_the_emotion_input_may_not_mean_what_it_meant_in_training() -> None:
    def note(labels: str, camera: str, size: tuple[int, int] | None) -> str:
        return face_label_note(LearnedFrom((labels, camera)), size)

    assert "distance cut" in note("distance", "vga", (640, 480))  # whatever the camera
    assert note("recall", "vga", (640, 480)) == ""  # the detector's recall at this camera's size
    assert note("recall", "qvga", (320, 240)) == ""
    text = note("recall", "vga", (320, 240))
    assert "640x480 images" in text and "expects 320x240" in text and "-p image_width:=640 -p image_height:=480" in text
    text = note("recall", "qvga", (640, 480))
    assert "320x240 images" in text and "-p image_width:=320 -p image_height:=240" in text
    assert "leave unchecked" in note("recall", "vga", None)


ROBOT_BAG = {"bag": "/b/robot", "world": "unknown", "camera_styles": {}, "face_labels": {}}
SIM_BAG = {"bag": "/b/sim", "world": "simulator", "camera_styles": {"heldout": 8}, "face_labels": {"recall": 8}}


def test_where_a_fine_tuned_network_learned_its_labels_is_carried_through_every_init() -> None:
    """A chain: trained in the simulator with recall labels (A), fine-tuned on a robot's bag and a simulated
    one (B), then on a bag of mixed rules (C); and runs that learned from bags alone."""
    a = learned_from({"env": {"face_labels": "recall", "face_recall_camera": "qvga"}})
    assert a == LearnedFrom(("recall", "qvga"))
    b = a.then_on([ROBOT_BAG, SIM_BAG])
    mixed = {**SIM_BAG, "face_labels": {"distance": 5, "recall": 3}}
    c = LearnedFrom.from_dict(b.to_dict()).then_on([mixed])  # as train-offline --init B reads it back
    assert c == LearnedFrom(("recall", "qvga"), (("mixed", 1), ("perception", 1), ("recall", 1)))
    assert learned_from({"learned_from": c.to_dict(), "env": {"face_labels": "distance"}}) == c  # not the preset's env
    alone = {"env": {}, "bags": ["/b/robot"], "init": None, "bag_sources": [ROBOT_BAG]}
    assert learned_from(alone) == LearnedFrom(None, (("perception", 1),))
    # train-offline runs recorded before learned_from: read from what they have
    assert learned_from({**alone, "init": {"checkpoint": "/r/c.pt"}}) == LearnedFrom("unrecorded", (("perception", 1),))
    old = {"env": {}, "bags": ["/b/1", "/b/2"]}  # from before bag_sources too: a robot's or simulated, unknown
    assert learned_from(old) == LearnedFrom(None, (("unsourced", 2),))
    assert bag_kind({"world": "simulator", "face_labels": {"invalid": 3}}) == "unrecorded"  # refused ground truths
    assert bag_kind({"world": "simulator", "face_labels": {"recall": 9, "invalid": 1}}) == "mixed"
    assert bag_kind({"world": "simulator", "face_labels": "recall"}) == "unrecorded"  # not a count of frames
    assert bag_kind({"bag": "/b"}) == "unsourced"
    for bad in ({"learned_from": {"simulator": "guess"}}, {"learned_from": {"simulator": None, "bags": {"x": 1}}},
                {"learned_from": {"simulator": None, "bags": {"perception": True}}}, {"learned_from": {"bags": {}}},
                {"learned_from": {"simulator": {"face_labels": "cut"}}}, {"learned_from": "recall"},
                {"learned_from": {"simulator": {"face_recall_camera": ["vga"]}}}):
        with pytest.raises(ValueError, match="learned_from"):
            learned_from(bad)
    for bad in ({"env": "flat"}, {"env": {}, "bags": 3}):
        with pytest.raises(ValueError, match="env|bags"):
            learned_from(bad)


ROBOT = "1 without simulator ground truth (a robot's: faces as its perception found them)"
UNLIKE = "faces were not, or may not have been, labelled as the robot's detector finds them"


def test_the_agent_says_what_a_fine_tuned_networks_faces_were_labelled_by() -> None:
    recall = ("recall", "vga")
    robot = LearnedFrom(recall, (("perception", 2),))
    assert face_label_note(robot, (640, 480)) == ""  # recall in training, then the robot's own
    note = face_label_note(LearnedFrom(recall, (("distance", 1), ("perception", 1))), (640, 480))
    assert note.startswith(f"the network was fine-tuned on 2 bags (1 simulated, faces labelled by distance; {ROBOT}): "
                           f"in 1 of them {UNLIKE}"), note
    note = face_label_note(LearnedFrom(("distance", "vga"), (("perception", 1),)), (640, 480))
    assert "distance cut" in note and note.endswith(f"; it was then fine-tuned on 1 bag ({ROBOT})"), note
    # both: the camera mode to fix, and a bag unlike the robot's
    note = face_label_note(LearnedFrom(("recall", "qvga"), (("distance", 1),)), (640, 480))
    assert "-p image_width:=320" in note and f"fine-tuned on 1 bag (1 simulated, faces labelled by distance): in it " \
        f"{UNLIKE}" in note, note
    assert face_label_note(LearnedFrom(None, (("perception", 3),)), (640, 480)) == ""  # a robot's bags alone
    note = face_label_note(LearnedFrom(None, (("mixed", 1), ("perception", 1))), (640, 480))
    assert note.startswith("the network learned only from 2 bags (1 simulated, labelled by several rules or partly "
                           f"not recorded; {ROBOT}): in 1 of them"), note
    note = face_label_note(LearnedFrom(None, (("unsourced", 2),)), (640, 480))
    assert note.startswith(f"the network learned only from 2 bags (2 whose source is not recorded): in 2 of them "
                           f"{UNLIKE}"), note
    note = face_label_note(LearnedFrom("unrecorded", (("perception", 1),)), (640, 480))
    assert note.startswith("how the simulator labelled the faces this network first learned from is not recorded"), note
    assert ActingConfig.from_mapping({"social": True, "env": {"num_emotion_classes": 4, "max_steps": 25},
                                      "learned_from": robot.to_dict()}).learned_from == robot


def test_bags_are_counted_by_the_size_of_their_images_where_a_detector_found_their_faces() -> None:
    sized = {**ROBOT_BAG, "image_sizes": {"640x480": 40}}
    learned = LearnedFrom(None).then_on([
        sized,
        {**SIM_BAG, "image_sizes": {"320x240": 8}},  # recall labels: counted
        {**SIM_BAG, "face_labels": {"distance": 8}, "image_sizes": {"320x240": 8}},  # the distance cut: not
        {**ROBOT_BAG, "image_sizes": {"640x480": 4, "320x240": 4}},
        ROBOT_BAG,  # read before image sizes were counted: not
    ])
    assert learned.cameras == (("320x240", 1), ("640x480", 1), ("mixed", 1))
    assert learned.bags == (("distance", 1), ("perception", 3), ("recall", 1))
    assert LearnedFrom.from_dict(learned.to_dict()) == learned
    assert LearnedFrom.from_dict({"simulator": None, "bags": {"perception": 1}}).cameras == ()  # before the key
    assert bag_camera({"image_sizes": {"big": 3}}) is None and bag_camera({"image_sizes": {}}) is None
    assert bag_camera({"image_sizes": {"640x480": 3, "big": 1}}) == "640x480"  # malformed entries are not sizes
    assert bag_camera({"image_sizes": {"640x480": 0}}) is None
    # a bag none of whose steps could be used counts no image: in bags, not in cameras
    assert LearnedFrom(None).then_on([{**ROBOT_BAG, "image_sizes": {}}]) == LearnedFrom(None, (("perception", 1),))
    for bad in ({"640x480": 0}, {"640by480": 1}, {"0x480": 2}, [1]):
        with pytest.raises(ValueError, match="learned_from.cameras"):
            learned_from({"learned_from": {"simulator": None, "cameras": bad}})


def test_the_agent_says_when_its_bags_faces_were_found_in_images_of_another_size() -> None:
    robot_vga = LearnedFrom(("recall", "vga"), (("perception", 1),), (("640x480", 1),))
    assert face_label_note(robot_vga, (640, 480)) == ""
    assert "another size" not in face_label_note(robot_vga, None)  # no expected size: nothing to compare
    note = face_label_note(robot_vga, (320, 240))
    assert note.startswith("the network learned face labels as the detector finds faces in 640x480 images"), note
    assert note.endswith("; the network was trained on 1 bag whose faces a detector found in images of another size "
                         "than the 320x240 this agent expects (1 640x480): a detector finds faces by their size in "
                         "pixels, so there the emotion input meant faces found at that size; fine-tune on bags "
                         f"recorded at 320x240, or run the camera (and perception) at 640x480 ({LINK})"), note
    # bags of another size than the simulator's recall curve: running the camera at the bags' size is not offered
    mixed_up = LearnedFrom(("recall", "qvga"), (("perception", 2),), (("640x480", 1), ("mixed", 1)))
    note = face_label_note(mixed_up, (640, 480))
    assert "trained on 1 bag whose faces a detector found in images of another size than the 640x480 this agent " \
           "expects (1 of several sizes)" in note, note  # the bag at 640x480 is not counted
    assert "run the camera (and perception) at" not in note.split("; the network was trained on")[1], note
    assert "no one camera size matches all it learned from: its simulator labels followed 320x240" in note, note
    alone = LearnedFrom(None, (("perception", 3),), (("320x240", 1), ("640x480", 1), ("mixed", 1)))
    note = face_label_note(alone, (640, 480))
    assert note.startswith("the network was trained on 2 bags whose faces a detector found in images of another "
                           "size than the 640x480 this agent expects (1 320x240 and 1 of several sizes): "), note
    assert note.endswith(f"fine-tune on bags recorded at 640x480 ({LINK})"), note
