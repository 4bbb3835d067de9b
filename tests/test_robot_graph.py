"""The robot graph by hand, as the README's desk rehearsal: the six lines of its robot block, started as
separate OS processes, with the NAOqi stand-in in place of Pepper and a video of a real smiling face
(scikit-image's astronaut) in place of the webcam.

Only NAOqi and the camera are stand-ins: the bridge speaks real qi RPC to the stand-in process,
perception runs the Haar cascade and the fer model on every frame, the agent acts with a
checkpoint, and the recorder writes a bag that offline training accepts.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import cv2
from graph import NodeProcess, readme_commands, ros_env, steps_logged, wait_for, with_params
from mcap_ros2.reader import read_ros2_messages
from photos import qvga
from skimage import data
from socialdqn_agent.config import build_config
from socialdqn_common import topics
from socialdqn_common.emotions import CLASS_NAMES
from socialdqn_common.messages import from_message
from socialdqn_common.records import ActionStatus
from socialdqn_data.bag import bag_summary, find_mcap
from socialdqn_data.dataset import RECORDER_MISSES, load_steps

BIN = Path(sys.executable).parent
STEPS = 4
ORDER = ("naoqi_standin", "camera_publisher", "hri_perception", "pepper_bridge", "socialdqn_recorder",
         "socialdqn_agent")


def write_face_video(path: Path, frames: int = 30) -> None:
    """A 3 s MJPG clip of the astronaut's smiling face, letterboxed as naoqi_driver2's 320x240."""
    frame = cv2.cvtColor(qvga(data.astronaut()), cv2.COLOR_RGB2BGR)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (320, 240))
    assert writer.isOpened()
    for _ in range(frames):
        writer.write(frame)
    writer.release()


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def rehearsal_argv(tmp: Path, checkpoint: Path) -> dict[str, list[str]]:
    """The README's lines with this test's stand-ins: a free port, a video file, temporary outputs."""
    commands = readme_commands("robot-commands")
    assert tuple(commands) == ORDER, f"README robot block changed: {list(commands)}"
    port = free_port()
    standin = commands["naoqi_standin"]
    standin[standin.index("--port") + 1] = str(port)
    standin[standin.index("--calls") + 1] = str(tmp / "naoqi_calls.jsonl")
    standin += ["--touch-probability", "1.0", "--gaze-probability", "1.0"]
    video = tmp / "face.avi"
    write_face_video(video)
    return {
        **commands,
        "naoqi_standin": standin,
        "camera_publisher": with_params(commands["camera_publisher"], source=video),
        "pepper_bridge": with_params(commands["pepper_bridge"], naoqi_url=f"tcp://127.0.0.1:{port}",
                                     offer_window_s=2.0, handshake_min_interval_s=0.0),
        "socialdqn_recorder": with_params(commands["socialdqn_recorder"], output_dir=tmp / "bags", bag_name="robot"),
        # the reference robot code's 8 frames at 8 fps keep the test short; the README keeps SimDRLSR's 1 s
        "socialdqn_agent": with_params(commands["socialdqn_agent"], checkpoint=checkpoint, frame_interval_s=0.125,
                                       epsilon=0.5),
    }


def test_the_robot_rehearsal_runs_and_records_a_trainable_bag(tmp_path: Path, checkpoint: Path) -> None:
    env = ros_env(30 + os.getpid() % 20, tmp_path / "roslog")
    argv = rehearsal_argv(tmp_path, checkpoint)
    nodes = {name: NodeProcess(name, argv[name], env, tmp_path) for name in ORDER}
    try:
        wait_for(lambda: steps_logged([nodes["socialdqn_agent"]]) >= STEPS, 150,
                 f"{STEPS} agent steps on the naoqi backend")
        for name, node in nodes.items():
            assert node.process.poll() is None, f"{name} exited:\n{node.text()}"
        assert "naoqi backend" in nodes["pepper_bridge"].text()
    finally:
        codes = {name: nodes[name].stop() for name in reversed(ORDER)}
    assert codes == dict.fromkeys(reversed(ORDER), 0), {n: nodes[n].text()[-2000:] for n, c in codes.items() if c}

    calls = [json.loads(line) for line in (tmp_path / "naoqi_calls.jsonl").read_text().splitlines()]
    methods = {(c["service"], c["method"]) for c in calls}
    assert ("ALMotion", "wakeUp") in methods and ("ALMotion", "rest") in methods  # started and restored
    assert not {m for _, m in methods} & {"move", "moveTo", "moveToward"}

    bag = tmp_path / "bags" / "robot"
    assert find_mcap(bag).exists() and "/pepper/action_status" in bag_summary(bag)
    statuses = [from_message(ActionStatus, m.ros_msg)
                for m in read_ros2_messages(str(find_mcap(bag)), topics=[topics.ACTION_STATUS])]
    assert statuses and {s.backend for s in statuses} == {"naoqi"}
    config = build_config("fast")
    steps, _, report = load_steps([bag], config.env.num_emotion_classes, config.rewards, progress=False)
    # as in test_graph: under CPU load the recorder may miss a camera frame or the frame signals the
    # agent got, and the cross-check then drops that transition; nothing else may be dropped
    assert len(steps) >= STEPS - 2 and set(report.dropped) <= RECORDER_MISSES, report
    assert {s.state_emotion for s in steps} == {CLASS_NAMES[4].index("positive")}, "the astronaut smiles"
