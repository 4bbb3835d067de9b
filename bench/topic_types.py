"""Every topic and its type on the running README graph, as `ros2 topic list -t` would print them.

Starts the five README nodes (exploring agent, untrained network), waits for a few agent steps and
a face, and lists the graph's topics from the ROS graph itself (a probe node's
``get_topic_names_and_types``); it says whether any topic still carries ``std_msgs/String``.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from graph import NodeProcess, readme_commands, ros_env, steps_logged, wait_for, with_params  # noqa: E402
from ros_probe import RosProbe  # noqa: E402

ORDER = ("sim_human", "hri_perception", "pepper_bridge", "socialdqn_recorder", "socialdqn_agent")
DOMAIN = 223


def main() -> int:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # the probe node of this process stays on the machine
    tmp = Path(tempfile.mkdtemp())
    commands = readme_commands()
    extra = {"socialdqn_recorder": {"output_dir": tmp / "bags", "bag_name": "b"},
             "socialdqn_agent": {"checkpoint": "''", "epsilon": 1.0}}
    nodes = [NodeProcess(name, with_params(commands[name], **extra.get(name, {})), ros_env(DOMAIN, tmp), tmp)
             for name in ORDER]
    probe = RosProbe("topic_types", DOMAIN)
    try:
        wait_for(lambda: steps_logged([nodes[-1]]) >= 3, 120, "three agent steps")
        types = probe.until(lambda: {t: n for t, n in probe.node.get_topic_names_and_types()
                                     if "/expression" in t} and dict(probe.node.get_topic_names_and_types()),
                            "a face's REP-155 topics", 60)
    finally:
        probe.close()
        for node in reversed(nodes):
            node.stop()
    print("| topic | type |\n|---|---|")
    for topic, names in sorted(types.items()):
        print(f"| `{topic}` | `{', '.join(names)}` |")
    strings = [topic for topic, names in types.items() if "std_msgs/msg/String" in names]
    print(f"\n{len(types)} topics; carrying std_msgs/String: {', '.join(strings) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
