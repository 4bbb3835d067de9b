"""Latency of the naoqi backend: an action published on /socialdqn/action -> its first NAOqi call.

The real pepper_bridge node (``backend:=naoqi``) runs as its own process; this process publishes
the actions and serves the NAOqi stand-in services with the real ``qi`` library on 127.0.0.1,
recording when each call arrives. Both ends read the same monotonic clock, so the figure is the
whole path: DDS hop, the bridge's bookkeeping, the hand-off to its action thread and one qi RPC.
On a robot the network to Pepper adds its round trip (Wi-Fi: a few ms) on top.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import rclpy
from _common import machine
from pepper_bridge.standin import NaoqiStandIn
from rclpy.qos import QoSProfile
from socialdqn_common import topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import ActionCommand, ActionStatus
from socialdqn_msgs import msg as wire

FIRST_CALL = {"look": ("ALBasicAwareness", "setEngagementMode"), "handshake": ("ALMotion", "angleInterpolation"),
              "wave": ("ALMotion", "angleInterpolation")}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--actions", type=int, default=60, help="how many of each measured action")
    parser.add_argument("--bridge-log", help="file for the bridge node's log")
    args = parser.parse_args()
    standin = NaoqiStandIn()
    url = standin.serve()
    arrivals: dict[tuple[str, str], list[float]] = {}
    arrived = threading.Condition()

    def on_call(call: dict) -> None:
        with arrived:
            arrivals.setdefault((call["service"], call["method"]), []).append(call["t"])
            arrived.notify_all()
    standin.log.listeners.append(on_call)

    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(170 + os.getpid() % 30),
           "ROS_LOG_DIR": tempfile.mkdtemp()}
    os.environ.update(env)
    bridge = subprocess.Popen(
        [str(Path(sys.executable).parent / "pepper_bridge"), "--ros-args", "-p", "backend:=naoqi",
         "-p", f"naoqi_url:={url}", "-p", "use_sim_time:=false", "-p", "offer_window_s:=0.5",
         "-p", "handshake_min_interval_s:=0.0", "-p", "greeting:=''", "-p", "idle_rest_s:=3600.0"],
        env=env, stdout=subprocess.DEVNULL,
        stderr=open(args.bridge_log, "w") if args.bridge_log else subprocess.DEVNULL)  # noqa: SIM115 - lives with it
    rclpy.init()
    node = rclpy.create_node("naoqi_latency_bench")
    action_pub = node.create_publisher(wire.ActionCommand, topics.ACTION, QoSProfile(depth=10))
    finished: list[ActionStatus] = []
    node.create_subscription(wire.ActionStatus, topics.ACTION_STATUS,
                             lambda msg: finished.append(from_message(ActionStatus, msg)), QoSProfile(depth=100))
    try:
        deadline = time.monotonic() + 30
        while (action_pub.get_subscription_count() == 0 or not standin.log.of("ALMotion", "wakeUp")) \
                and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        def final(done: int) -> ActionStatus | None:
            return next((s for s in finished[done:] if s.state in ("finished", "aborted", "rejected")), None)

        while True:  # the bridge accepts commands once it has set the robot up, a moment after wakeUp
            done = len(finished)
            action_pub.publish(to_message(ActionCommand(id=f"warmup-{done}", action="wait", agent="bench")))
            while final(done) is None and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            if final(done) is not None and final(done).state == "finished":
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"the bridge accepted no command within 30 s; statuses {finished}")
            time.sleep(0.2)
        latencies: dict[str, list[float]] = {name: [] for name in FIRST_CALL}
        for name in ("look", "wave", "handshake"):
            key = FIRST_CALL[name]
            for _ in range(args.actions):
                seen = len(arrivals.get(key, []))
                done = len(finished)
                sent = time.monotonic()
                action_pub.publish(to_message(ActionCommand(id=f"bench-{done}", action=name, agent="bench")))
                with arrived:
                    if not arrived.wait_for(lambda key=key, seen=seen: len(arrivals.get(key, [])) > seen, timeout=10):
                        raise RuntimeError(f"{name}: no {key} call within 10 s; statuses {finished[done:]}")
                latencies[name].append((arrivals[key][seen] - sent) * 1e3)
                while final(done) is None:
                    rclpy.spin_once(node, timeout_sec=0.05)
        print(f"naoqi backend, action published -> first NAOqi call ({machine()}):")
        for name, values in latencies.items():
            print(f"  {name:<9} n={len(values)}  p50 {statistics.median(values):.2f} ms  "
                  f"p99 {percentile(values, 0.99):.2f} ms  max {max(values):.2f} ms")
    finally:
        bridge.terminate()
        bridge.wait(20)
        node.destroy_node()
        rclpy.try_shutdown()
        standin.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
