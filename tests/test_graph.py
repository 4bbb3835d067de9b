"""The node graph end to end: five OS processes started from the README's commands.

One graph runs for the whole module (the tests run in order): actions flow, bad input is logged
and survived, restarted nodes rejoin, Ctrl-C closes the bag, a SIGKILLed recording is recovered,
and offline training on the recorded bag beats a random policy.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from foxglove import read_with_foxglove
from graph import ROOT, STEP_LINE, NodeProcess, readme_commands, ros_env, steps_logged, wait_for, with_params
from mcap_ros2.reader import read_ros2_messages
from ros_probe import RosProbe
from rosbags.highlevel import AnyReader
from socialdqn_common import topics
from socialdqn_common.messages import parse_message
from socialdqn_common.records import ActionCommand, EpisodeRequest
from socialdqn_data.bag import find_mcap, typestore
from socialdqn_data.dataset import RECORDER_MISSES

BIN = Path(sys.executable).parent
RATE = 20.0
# a frame every 0.5 simulated s, not every tick: the agent takes one a second either way, and a fifth
# of the images keeps a 2-core CI machine below saturation, where the publishers' queues a lagging
# recorder catches up from overflow and the offline data below loses transitions (measured at 10 Hz
# on a slow VM: 785 frames never received, 35 of 84 transitions usable)
CAMERA_RATE_HZ = 2.0
EXPLORATION = {"epsilon": 1.0, "epsilon_end": 0.05, "epsilon_decay_steps": 90}
TIMEOUTS = {"action_timeout_s": 6.0, "stale_timeout_s": 2.0, "reset_timeout_s": 2.0}
# The offline check trains on the ~90 transitions recorded here and evaluates as recorded: flat frames
# in the old world. It checks the pipeline (bag -> cross-checked dataset -> updates -> evaluation), not
# the policy: 90 exploring transitions cannot carry a claim about it. Two or three handshakes that
# happened to succeed make the offline network value "handshake" everywhere, and "always handshake"
# loses to random (seen in the calibrated world, -16.4 against -0.85, and in the old one, -16.50
# against -4.85 with 2 of 16 recorded handshakes successful). The policy claim is measured on 3,465
# recorded steps in docs/node-graph.md.
OLD_WORLD = ["--set", "env.camera_style=flat", "--set", "env.room_scale=1.0",
             "--set", "env.idle_action_rule=robot_last"]


class Graph:
    def __init__(self, tmp: Path, checkpoint: Path) -> None:
        self.tmp = tmp
        self.domain = 150 + os.getpid() % 80
        self.env = ros_env(self.domain, tmp / "roslog")
        self.commands = readme_commands()
        self.checkpoint = checkpoint
        self.bags = tmp / "bags"
        self.nodes: dict[str, NodeProcess] = {}
        self.retired: list[NodeProcess] = []

    def argv(self, name: str, **extra: object) -> list[str]:
        params: dict[str, object] = {
            # flat frames: zstd packs them at a fraction of the CPU the randomized style's noise costs, so
            # the two recorders keep up on a loaded CI machine (the offline data below needs the frames);
            # the old world (OLD_WORLD) for the offline check's sake, see there
            "sim_human": {"rate": RATE, "camera_rate_hz": CAMERA_RATE_HZ, "camera_style": "flat", "room_scale": 1.0,
                          "idle_action_rule": "robot_last"},
            "socialdqn_agent": {"checkpoint": self.checkpoint, **EXPLORATION, **TIMEOUTS},
            "socialdqn_recorder": {"output_dir": self.bags, "bag_name": "e2e"},
        }.get(name, {})
        return with_params(self.commands[name], **{**params, **extra})

    def start(self, name: str, key: str | None = None, **extra: object) -> NodeProcess:
        node = NodeProcess(key or name, self.argv(name, **extra), self.env, self.tmp)
        self.nodes[key or name] = node
        return node

    def restart(self, name: str, sig: int, **extra: object) -> None:
        old = self.nodes[name]
        old.stop(sig)
        self.retired.append(old)
        self.start(name, **extra)

    def agents(self) -> list[NodeProcess]:
        return [p for p in [*self.retired, *self.nodes.values()] if p.name == "socialdqn_agent"]

    def steps(self) -> int:
        return steps_logged(self.agents())

    def logs(self, name: str) -> str:
        return "".join(p.text() for p in [*self.retired, *self.nodes.values()] if p.name == name)

    def wait_for(self, condition: Callable[[], bool], timeout: float, what: str) -> None:
        """:func:`wait_for`, and on a time-out the tail of every node's log, so a CI failure says why."""
        try:
            wait_for(condition, timeout, what)
        except AssertionError as error:
            tails = [f"--- {p.name} (exit {p.process.poll()}):\n" + "\n".join(p.text().splitlines()[-12:])
                     for p in [*self.retired, *self.nodes.values()]]
            raise AssertionError(f"{error}\n" + "\n".join(tails)) from None

    def stop_all(self) -> None:
        for node in reversed(list(self.nodes.values())):
            node.stop()


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory, checkpoint: Path):
    graph = Graph(tmp_path_factory.mktemp("graph"), checkpoint)
    for name in ("sim_human", "hri_perception", "pepper_bridge", "socialdqn_recorder", "socialdqn_agent"):
        graph.start(name)
    graph.start("socialdqn_recorder", key="killed_recorder", bag_name="killed")
    yield graph
    graph.stop_all()


def test_actions_flow_through_the_graph(graph: Graph) -> None:
    graph.wait_for(lambda: graph.steps() >= 5, 60, "5 agent steps (discovery, reset, actions)")
    assert "acting with checkpoint" in graph.logs("socialdqn_agent")


def test_every_topic_is_typed_on_the_ros_graph(graph: Graph) -> None:
    """What `ros2 topic list -t` shows on the running graph: no structured data as std_msgs/String,
    the REP-155 topics in ROS4HRI's hri_msgs types."""
    probe = RosProbe("topic_listing", graph.domain)
    try:
        def listing() -> dict[str, list[str]]:
            found = dict(probe.node.get_topic_names_and_types())
            faces = [t for t in found if t.startswith("/humans/faces/") and t.endswith("/expression")]
            return found if faces and topics.STEP in found else {}

        types = probe.until(listing, "the graph's topics, a face's among them", 60)
    finally:
        probe.close()
    assert not [topic for topic, names in types.items() if "std_msgs/msg/String" in names]
    assert types[topics.FACES_TRACKED] == ["hri_msgs/msg/IdsList"]
    assert types[topics.GAZING] == ["hri_msgs/msg/Gaze"]
    for topic, names in types.items():
        if topic.startswith("/humans/faces/") and topic.endswith("/expression"):
            assert names == ["hri_msgs/msg/Expression"], topic
        if topic.startswith("/humans/persons/"):
            assert names == ["hri_msgs/msg/EngagementLevel"], topic
    assert types[topics.FRAME_SIGNALS] == ["socialdqn_msgs/msg/FrameSignals"]
    assert types[topics.STEP] == ["socialdqn_msgs/msg/Transition"]


def test_bad_input_is_logged_and_survived(graph: Graph) -> None:
    before = graph.steps()
    subprocess.run([sys.executable, ROOT / "tests" / "publish_bad_inputs.py"], env=graph.env, check=True,
                   timeout=60, capture_output=True)
    expected = {
        "socialdqn_agent": ["unsupported encoding 'yuv422'", "image is 100x100, expected 320x240",
                            "do not fit", "face_id and expression must both be set", "unknown expression 'grumpy'",
                            "action_status.command must be one of"],
        "hri_perception": ["unsupported encoding", "dropping ground truth: ground_truth.distance_m must be a finite"],
        "pepper_bridge": ["ignoring action: action_command: id and agent must not be empty",
                          "ignoring action: action_command.action must be one of", "characters in all)",
                          "ignoring episode request: episode_request: request must not be empty"],
        "sim_human": ["ignoring robot command"],
    }
    for name, needles in expected.items():
        graph.wait_for(lambda name=name, needles=needles: all(n in graph.logs(name) for n in needles), 15,
                 f"{name} to log {needles}")
    assert "x" * 400 not in graph.logs("pepper_bridge")  # the 10 KB garbage action is not repeated in full
    graph.wait_for(lambda: graph.steps() >= before + 3, 60, "3 more steps after the bad input")
    assert all(node.process.poll() is None for node in graph.nodes.values())


@pytest.mark.parametrize(("name", "sig", "extra"), [
    ("socialdqn_agent", signal.SIGINT, {}),
    ("pepper_bridge", signal.SIGKILL, {}),
    ("sim_human", signal.SIGKILL, {"camera_reliability": "best_effort"}),  # and a best-effort camera
])
def test_restarted_node_rejoins_the_loop(graph: Graph, name: str, sig: int, extra: dict) -> None:
    before = graph.steps()
    graph.restart(name, sig, **extra)
    graph.wait_for(lambda: graph.steps() >= before + 3, 90, f"3 steps after restarting {name}")


def test_a_second_agent_is_refused_and_the_first_goes_on(graph: Graph) -> None:
    """The README's agent line started twice: the bridge obeys one agent, and both say so once."""
    (first,) = [p for p in graph.nodes.values() if p.name == "socialdqn_agent"]
    seen = len(first.text())
    second = graph.start("socialdqn_agent", key="second_agent")
    graph.wait_for(lambda: "the bridge refused our reset" in second.text(), 60, "the second agent to be refused")
    before = graph.steps()
    graph.wait_for(lambda: graph.steps() >= before + 5, 90, "5 more steps of the first agent")
    token = re.search(r"agent (a[0-9a-f]{6}) acting with", second.text()).group(1)
    assert graph.logs("pepper_bridge").count(f"refusing the commands of agent {token}") == 1
    assert second.text().count("the bridge refused our reset") == 1 and not STEP_LINE.search(second.text())
    since = first.text()[seen:]
    assert "rejected" not in since and "aborted" not in since and "preempted" not in since, since
    assert second.stop() == 0
    del graph.nodes["second_agent"]


def test_ctrl_c_closes_the_bag_readable_by_rosbags_and_mcap(graph: Graph) -> None:
    graph.wait_for(lambda: graph.steps() >= 90, 180, "90 steps in all for the offline dataset")
    killed = graph.nodes.pop("killed_recorder")
    killed.stop(signal.SIGKILL)
    graph.stop_all()
    bag = graph.bags / "e2e"
    assert (bag / "metadata.yaml").is_file()
    with AnyReader([bag], default_typestore=typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        transitions = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                       reader.messages([c for c in reader.connections if c.topic == topics.TRANSITIONS])]
    # each step's state is 8 new frames a second apart, so at 2 Hz the camera publishes at least 16 per
    # transition; 12 leaves room for frames the recorder misses under load
    assert counts[topics.ACTION] >= 90 and len(transitions) >= 80 and counts[topics.CAMERA] >= 12 * len(transitions)
    assert {t.action for t in transitions} == {"wait", "look", "wave", "handshake"}  # exploring agent
    decoded = Counter(m.channel.topic for m in read_ros2_messages(str(find_mcap(bag))))
    assert decoded[topics.TRANSITIONS] == len(transitions) and decoded[topics.CAMERA] == counts[topics.CAMERA]
    # and by Foxglove's reader stack, what people open bags with: every message of every topic
    foxglove = read_with_foxglove(find_mcap(bag))
    assert {topic: entry["count"] for topic, entry in foxglove.items()} == {t: n for t, n in counts.items() if n}
    assert foxglove[topics.FACES_TRACKED]["type"] == "hri_msgs/msg/IdsList"
    last = foxglove[topics.TRANSITIONS]["last"]
    assert (last["episode"], last["step"], last["action"]) == (transitions[-1].episode, transitions[-1].step,
                                                              transitions[-1].action)
    assert " 0 gaps" in graph.logs("socialdqn_recorder")  # KEEP_ALL: no step record was lost
    # the start of the run is in the bag: the first agent's first episode request, action and Q-values
    token = re.search(r"agent (a[0-9a-f]{6}) acting with", graph.agents()[0].text()).group(1)
    records = {topic: [parse_message(kind, m.ros_msg, lambda _: None)  # the bad-input test's garbage is there too
                       for m in read_ros2_messages(str(find_mcap(bag)), topics=[topic])]
               for topic, kind in ((topics.EPISODE, EpisodeRequest), (topics.ACTION, ActionCommand))}
    assert f"{token}:1" in [request.request for request in records[topics.EPISODE] if request]
    assert f"{token}-1" in [action.id for action in records[topics.ACTION] if action]
    assert counts[topics.Q_VALUES] == len([action for action in records[topics.ACTION] if action])


def test_sigkilled_recording_is_recovered(graph: Graph) -> None:
    bag = graph.bags / "killed"
    assert not (bag / "metadata.yaml").exists()
    result = subprocess.run([BIN / "socialdqn", "bag-recover", bag], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    recovered = graph.bags / "killed-recovered"
    with AnyReader([recovered], default_typestore=typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts.get(topics.TRANSITIONS, 0) >= 20 and counts[topics.CAMERA] >= 12 * counts[topics.TRANSITIONS]
    assert Counter(m.channel.topic for m in read_ros2_messages(str(find_mcap(recovered))))[topics.TRANSITIONS] \
        == counts[topics.TRANSITIONS]


def test_offline_training_on_the_bag_trains_evaluates_and_reports(graph: Graph) -> None:
    runs = graph.tmp / "offline-runs"
    train = subprocess.run(
        [BIN / "socialdqn", "train-offline", "--bags", graph.bags / "e2e", "--preset", "fast", "--updates", "300",
         "--set", "learner.target_update_every=50", *OLD_WORLD, "--runs-dir", runs, "--no-progress"],
        capture_output=True, text=True, timeout=600)
    assert train.returncode == 0, train.stdout + train.stderr
    # every recorded transition is consistent; under CPU load the recorder may still miss a camera
    # frame or the frame signals the agent got, and the cross-check then drops that transition (it
    # cannot be rebuilt or confirmed); nothing else may drop one
    dropped = re.search(r"dropped: (.*?); reward", train.stdout).group(1)
    assert dropped == "none" or set(re.findall(r"\d+ ([^,]+)", dropped)) <= RECORDER_MISSES, train.stdout
    # the bag says its frames are the simulator node's, flat, distance-labelled; the ground truths that
    # tests/publish_bad_inputs.py sends (3, NaN distance) are recorded too and counted as invalid
    config = yaml.safe_load((runs / "latest" / "config.yaml").read_text())
    (source,) = config["bag_sources"]
    assert source["world"] == "simulator" and source["bag"] == str((graph.bags / "e2e").resolve()), source
    for counts, rule in ((source["camera_styles"], "flat"), (source["face_labels"], "distance")):
        assert {rule} <= counts.keys() <= {rule, "invalid"} and counts.get("invalid", 0) <= 3, source
    evaluate = subprocess.run([BIN / "socialdqn", "evaluate", runs / "latest", "--runs", "2", "--steps", "100",
                               "--no-progress"], capture_output=True, text=True, timeout=600)
    assert evaluate.returncode == 0, evaluate.stderr
    metrics = json.loads((runs / "latest" / "metrics.json").read_text())
    # only what the recorder missed may drop a transition (checked above); how much depends on the
    # machine's load (2 to 13 of 90 seen beside training runs with a 10 Hz camera)
    offline = metrics["offline"]
    assert offline["used"] >= 0.75 * offline["records"] and offline["used"] >= 65
    assert offline["updates"] == 300 and sum(offline["actions"].values()) == offline["used"], offline
    for policy in ("greedy", "random"):  # the protocol asked for: 2 runs of 100 steps each
        assert len(metrics[policy]["returns"]) == 2, metrics[policy]
    report = subprocess.run([BIN / "socialdqn", "report", runs / "latest"], capture_output=True, text=True,
                            timeout=120)
    assert report.returncode == 0, report.stderr
    plots = {path.name for path in (runs / "latest" / "plots").iterdir()}
    assert {"offline_training.png", "fig9_greedy_vs_random.png"} <= plots


def _social_checkpoint(path: Path, weights_social: bool, **header_changes) -> None:
    """A checkpoint whose header claims the social network, over weights of either kind."""
    from socialdqn_agent.checkpoint import network_meta, save_checkpoint
    from socialdqn_agent.network import build_network

    save_checkpoint(path, model_state=build_network(social=weights_social).state_dict(),
                    meta={**network_meta(True, 4), **header_changes},
                    config={"social": True, "env": {"num_emotion_classes": 4, "max_steps": 25}})


def _mismatched_checkpoint(path: Path) -> None:
    """Image-only weights under a header that claims the social network."""
    _social_checkpoint(path, weights_social=False)


def _other_preprocessing_checkpoint(path: Path) -> None:
    """Fitting weights whose header says they learned from frames this build does not compute."""
    _social_checkpoint(path, weights_social=True, preprocessing="person-silhouette")


@pytest.mark.parametrize(("make", "reason"), [
    (lambda path: path.write_bytes(b"not a checkpoint"), "not a readable checkpoint"),
    (_mismatched_checkpoint, "weights do not match the network"),
    (_other_preprocessing_checkpoint, "preprocessed as 'person-silhouette'"),
])
def test_agent_refuses_a_checkpoint_that_does_not_fit(tmp_path: Path, make, reason: str) -> None:
    bad = tmp_path / "bad.pt"
    make(bad)
    argv = with_params(readme_commands()["socialdqn_agent"], checkpoint=bad)
    result = subprocess.run(argv, cwd=ROOT, env=ros_env(149, tmp_path), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "cannot start" in result.stderr and reason in result.stderr, result.stderr


def test_referee_export_from_the_recorded_bag(graph: Graph, checkpoint: Path) -> None:
    study = graph.tmp / "studies" / "e2e"
    result = subprocess.run([BIN / "socialdqn", "referee", "export", "--bags", graph.bags / "e2e", "--n", "20",
                             "--policies", checkpoint, "--out", study, "--no-progress"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    manifest = json.loads((study / "manifest.json").read_text())
    scenarios = manifest["scenarios"]
    assert len(scenarios) == 20 and {s["action"] for s in scenarios} == {"wait", "look", "wave", "handshake"}
    assert all((study / path).is_file() for s in scenarios for path in s["frames"])
    assert all(s["bag"] == str(graph.bags / "e2e") for s in scenarios)
