"""A robot install (agent, bridge, perception, recorder) needs neither the simulator, gymnasium,
Flask nor matplotlib: its packages do not declare them, and its nodes start without them.

Not done here: installing just those packages into a fresh venv (the pip ROS wheels and torch are
about 1 GB); the import guard below checks the same property in this venv.
"""

from __future__ import annotations

import os
import re
import sys
from importlib import metadata
from pathlib import Path

import pytest
from graph import NodeProcess, ros_env, wait_for
from robot_side import TRAINING_SIDE

HERE = Path(__file__).resolve().parent
DOMAIN = 50 + os.getpid() % 10
ROBOT_PACKAGES = ("socialdqn_common", "hri_perception", "pepper_bridge", "socialdqn_data", "socialdqn_agent")


def base_requirements(dist: str) -> set[str]:
    """The distribution names ``dist`` requires outside any extra."""
    names = set()
    for requirement in metadata.requires(dist) or []:
        if "extra ==" in requirement:
            continue
        names.add(re.split(r"[<>=!~ ;\[]", requirement, maxsplit=1)[0].lower().replace("-", "_"))
    return names


def test_robot_packages_do_not_declare_the_training_side() -> None:
    closure, todo = set(), list(ROBOT_PACKAGES)
    while todo:  # the workspace packages' own requirements, transitively
        dist = todo.pop()
        for name in base_requirements(dist):
            if name in ROBOT_PACKAGES and name not in closure:
                todo.append(name)
            closure.add(name)
    assert not closure & {name.lower() for name in TRAINING_SIDE}, closure
    training = {re.split(r"[<>=!~ ;\[]", r, maxsplit=1)[0] for r in metadata.requires("socialdqn_agent")
                if 'extra == "training"' in r}
    assert {"sim_human", "matplotlib", "ray", "rliable"} <= training  # `pip install socialdqn_agent[training]`


@pytest.mark.parametrize(("module", "args", "ready"), [
    ("socialdqn_agent.agent_node", ["-p", "preset:=fast"], "acting with an UNTRAINED network"),
    ("socialdqn_data.recorder_node", ["-p", "bag_name:=robot"], "recording"),
    ("hri_perception.node", ["-p", "detector:=haar_fer"], "perception ready, detector haar_fer"),
    ("pepper_bridge.node", ["-p", "backend:=sim"], "bridge ready, backend sim"),
], ids=lambda value: value if isinstance(value, str) and "." in value else None)
def test_robot_side_nodes_start_without_the_training_side(tmp_path: Path, module: str, args: list[str],
                                                          ready: str) -> None:
    extra = ["-p", f"output_dir:={tmp_path}"] if module.endswith("recorder_node") else []
    process = NodeProcess(module, [sys.executable, str(HERE / "robot_side.py"), module, "--ros-args", *args,
                                   *extra], ros_env(DOMAIN, tmp_path), tmp_path)
    try:
        wait_for(lambda: ready in process.text() or process.process.poll() is not None, 60, f"{module} to start")
        assert ready in process.text(), process.text()
    finally:
        assert process.stop() == 0, process.text()
