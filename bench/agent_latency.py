"""Latency of the agent node: the 8th frame of a state arriving -> the action published.

The real agent node runs as its own process; this process plays simulator, perception and
bridge on loopback: it answers resets and actions at once and publishes each state's 8 frames
(image + frame signals) back to back. Latency is measured here from publishing the 8th frame's
last message to receiving the action, so it includes both DDS hops (about 1 ms together).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from _common import machine
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest, FrameSignals
from socialdqn_msgs import msg as wire

ROOT = Path(__file__).resolve().parents[1]
S = 1_000_000_000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--agent-log", help="file for the agent node's log")
    parser.add_argument("--checkpoint", default="''", help="checkpoint for the agent ('' = untrained network)")
    args = parser.parse_args()
    domain = 200 + os.getpid() % 30
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain),
           "ROS_LOG_DIR": tempfile.mkdtemp()}
    os.environ.update(env)
    agent = subprocess.Popen(
        [str(Path(sys.executable).parent / "socialdqn_agent"), "--ros-args", "--params-file",
         str(ROOT / "src/socialdqn_agent/config/socialdqn_agent.yaml"), "-p", f"checkpoint:={args.checkpoint}",
         "-p", "use_sim_time:=false", "-p", "max_steps:=1000000", "-p", "device:=cpu"],
        env=env, stdout=subprocess.DEVNULL,
        stderr=open(args.agent_log, "w") if args.agent_log else subprocess.DEVNULL)  # noqa: SIM115 - lives with the agent
    rclpy.init()
    node = rclpy.create_node("agent_latency_bench")
    reliable = QoSProfile(depth=100)
    image_pub = node.create_publisher(Image, topics.CAMERA, QoSProfile(depth=10))
    signals_pub = node.create_publisher(wire.FrameSignals, topics.FRAME_SIGNALS, reliable)
    status_pub = node.create_publisher(wire.ActionStatus, topics.ACTION_STATUS, reliable)
    state = {"request": None, "action": None, "t_action": 0.0}

    def on_episode(msg: wire.EpisodeRequest) -> None:
        state["request"] = from_message(EpisodeRequest, msg).request

    def on_action(msg: wire.ActionCommand) -> None:
        state["action"], state["t_action"] = from_message(ActionCommand, msg), time.perf_counter()

    node.create_subscription(wire.EpisodeRequest, topics.EPISODE, on_episode, reliable)
    node.create_subscription(wire.ActionCommand, topics.ACTION, on_action, QoSProfile(depth=10))
    gray = np.random.default_rng(0).integers(0, 255, (240, 320), dtype=np.uint8).tobytes()
    now = 1000 * S
    counter = 0

    def status(command: str, phase: str, **extra) -> None:
        status_pub.publish(to_message(ActionStatus(id=f"bench-{counter}", command=command, state=phase,
                                                   stamp_ns=now, **extra)))

    def spin_until(condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(node, timeout_sec=0.005)
        return True

    if not spin_until(lambda: state["request"] is not None, 60):
        raise SystemExit("the agent never requested an episode")
    latencies: list[float] = []
    answered, warmup = None, 10
    while len(latencies) < args.steps:
        if state["request"] != answered:  # (re)sent resets are answered: early messages can miss discovery
            answered = state["request"]
            status("reset", "finished", request=answered)
        finished = now
        state["action"] = None
        for k in range(1, 9):
            now = finished + k * S
            image = Image(height=240, width=320, encoding="mono8", step=320, data=gray)
            image.header.stamp.sec, image.header.stamp.nanosec = divmod(now, S)
            image_pub.publish(image)
            t_sent = time.perf_counter()
            signals_pub.publish(to_message(FrameSignals(stamp_ns=now, face_id="f1", expression="happy")))
            rclpy.spin_once(node, timeout_sec=0.002)
        if not spin_until(lambda: state["action"] is not None, 2.0):
            continue  # a message was lost to discovery: the agent starts over, so do we
        if warmup:
            warmup -= 1
        else:
            latencies.append((state["t_action"] - t_sent) * 1e3)
        counter += 1
        command = state["action"]
        status(command.action, "started", request=command.id)
        now += 3 * S
        status(command.action, "finished", request=command.id)
        spin_until(lambda: False, 0.02)  # as on the robot, frames come after the finish (topics are not ordered)
    node.destroy_node()
    rclpy.shutdown()
    agent.terminate()
    agent.wait(10)
    latencies.sort()
    p99 = latencies[min(len(latencies) - 1, int(0.99 * len(latencies)))]
    print(f"machine: {machine()}")
    print(f"agent latency, 8th frame -> action, {len(latencies)} steps: p50 {statistics.median(latencies):.2f} ms, "
          f"p99 {p99:.2f} ms, max {latencies[-1]:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
