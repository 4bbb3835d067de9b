"""Accelerated graph throughput: the five README nodes at a given simulator rate, steps per second.

Starts the graph exactly as the README does (exploring agent, untrained network), lets it run
for ``--seconds``, stops it with Ctrl-C, and reports agent steps per wall second, the simulated
speed-up reached, and whether the recorder saw every transition.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _common import machine  # noqa: E402
from graph import NodeProcess, readme_commands, ros_env, steps_logged, wait_for, with_params  # noqa: E402

ORDER = ("sim_human", "hri_perception", "pepper_bridge", "socialdqn_recorder", "socialdqn_agent")


def run(rate: float, seconds: float, domain: int) -> str:
    tmp = Path(tempfile.mkdtemp())
    env = ros_env(domain, tmp)
    commands = readme_commands()
    extra = {"sim_human": {"rate": rate}, "socialdqn_recorder": {"output_dir": tmp / "bags", "bag_name": "b"},
             "socialdqn_agent": {"checkpoint": "''", "epsilon": 1.0}}
    nodes = [NodeProcess(name, with_params(commands[name], **extra.get(name, {})), env, tmp) for name in ORDER]
    agent, recorder = nodes[-1], nodes[3]
    try:
        wait_for(lambda: steps_logged([agent]) >= 2, 60, "the first steps")
        first, start = steps_logged([agent]), time.monotonic()
        time.sleep(seconds)  # a measurement window, not a wait for a condition
        steps, elapsed = steps_logged([agent]) - first, time.monotonic() - start
    finally:
        for node in reversed(nodes):
            node.stop()
    closed = re.search(r"(\d+) transitions, (\d+) gaps", recorder.text())
    stale = agent.text().count("stale input")
    sim_seconds = steps * 11.2  # mean simulated step: ~3.2 s action + 8 s of frames
    return (f"rate {rate:>5g}: {steps / elapsed:5.2f} steps/s ({steps} steps in {elapsed:.0f} s, about "
            f"{sim_seconds / elapsed:4.1f}x real time), recorder {closed.group(1) if closed else '?'} transitions "
            f"with {closed.group(2) if closed else '?'} gaps, {stale} stale-input waits")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rates", type=float, nargs="+", default=[10.0, 30.0, 60.0])
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    print(f"machine: {machine()}")
    for i, rate in enumerate(args.rates):
        print(run(rate, args.seconds, 210 + i), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
