"""Record experience as on a robot: the README graph with an exploring agent, the simulator in any style.

Starts the five README nodes (``sim_human -p camera_style:=STYLE``, an agent acting with
``--checkpoint`` and epsilon from 1.0 to 0.05 over ``--decay`` decisions), lets them run for
``--seconds`` at simulator ``--rate``, stops them with Ctrl-C and prints what the recorder wrote.
The bag is what ``socialdqn train-offline --init RUN --bags BAG`` fine-tunes on: for the held-out
style it stands for the robot's camera, a domain the policy was never trained in.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from graph import NodeProcess, readme_commands, ros_env, steps_logged, wait_for, with_params  # noqa: E402
from socialdqn_common.emotions import DEFAULT_FACE_LABELS, FACE_LABELS  # noqa: E402

ORDER = ("sim_human", "hri_perception", "pepper_bridge", "socialdqn_recorder", "socialdqn_agent")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--style", default="heldout")
    parser.add_argument("--face-labels", choices=FACE_LABELS, default=DEFAULT_FACE_LABELS,
                        help="the simulator's face-labelling rule (recall: as the robot's detector finds faces)")
    parser.add_argument("--checkpoint", default="''", help="run folder the exploring agent acts with")
    parser.add_argument("--bags", type=Path, required=True, help="folder for the bag")
    parser.add_argument("--name", default="recorded")
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--decay", type=int, default=500, help="decisions over which epsilon goes 1.0 -> 0.05")
    parser.add_argument("--seed", type=int, default=0,
                        help="of the simulated humans and the agent's exploration: another seed, other experience")
    args = parser.parse_args()
    logs = args.bags / f"{args.name}-logs"
    logs.mkdir(parents=True, exist_ok=True)
    env = ros_env(200 + os.getpid() % 30, logs)
    extra = {"sim_human": {"rate": args.rate, "camera_style": args.style, "seed": args.seed,
                           "face_labels": args.face_labels},
             "socialdqn_recorder": {"output_dir": args.bags.resolve(), "bag_name": args.name},
             "socialdqn_agent": {"checkpoint": args.checkpoint, "epsilon": 1.0, "epsilon_end": 0.05,
                                 "epsilon_decay_steps": args.decay, "seed": args.seed}}
    commands = readme_commands()
    nodes = [NodeProcess(name, with_params(commands[name], **extra.get(name, {})), env, logs) for name in ORDER]
    agent, recorder = nodes[-1], nodes[3]
    start = time.monotonic()
    try:
        wait_for(lambda: steps_logged([agent]) >= 1, 120, "the first step")
        time.sleep(args.seconds)  # the recording window, not a wait for a condition
    finally:
        for node in reversed(nodes):
            node.stop()
    closed = re.search(r"closed .*", recorder.text())
    print(f"{steps_logged([agent])} agent steps in {time.monotonic() - start:.0f} s at rate {args.rate:g}, "
          f"style {args.style}, face labels {args.face_labels}; "
          f"recorder: {closed.group(0) if closed else recorder.text()[-500:]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
