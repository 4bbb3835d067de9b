"""A robot install (agent, bridge, perception, recorder) needs neither the simulator, gymnasium,
Flask nor matplotlib: its packages do not declare them, and its nodes start without them, both here
with those imports refused and from a fresh venv that ``tools/install-robot.sh`` fills with just the
robot-side packages (about 1.5 GB and 2-4 minutes: the ROS wheels, torch, the interface build).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from graph import NodeProcess, ros_env, wait_for
from robot_side import TRAINING_SIDE

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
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
    # an untrained network learned from no face labels, so nothing is said about how they were made
    assert "distance cut" not in process.text(), process.text()


def test_training_commands_say_what_to_install_and_bag_commands_work(tmp_path: Path) -> None:
    def socialdqn(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(HERE / "robot_side.py"), "socialdqn_agent.cli", *args],
                              capture_output=True, text=True, timeout=120)

    refused = socialdqn("train", "--preset", "fast", "--runs-dir", str(tmp_path))
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr.strip().splitlines() == [
        "socialdqn train: error: sim_human is not installed: this command is part of the training side "
        "(pip install 'socialdqn_agent[training]'); a robot install has the bag commands"]
    assert socialdqn("sweep", "--out", str(tmp_path / "s")).returncode == 2
    missing = socialdqn("bag-info", str(tmp_path / "no-bag"))
    assert missing.returncode == 2 and "bag-info: error" in missing.stderr and "training side" not in missing.stderr


@pytest.fixture(scope="module")
def robot_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    venv = tmp_path_factory.mktemp("robot") / "venv"
    done = subprocess.run([str(ROOT / "tools" / "install-robot.sh"), str(venv)], capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return venv


def clean_env(venv: Path, log_dir: Path) -> dict[str, str]:
    """Nothing of this venv or the workspace: the robot venv's own scripts on a bare PATH."""
    return {"HOME": str(log_dir), "PATH": f"{venv / 'bin'}:/usr/bin:/bin", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(DOMAIN), "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1"}


def test_fresh_robot_venv_holds_no_training_side(robot_venv: Path) -> None:
    listed = subprocess.run([str(robot_venv / "bin" / "python"), "-m", "pip", "list", "--format=freeze"],
                            capture_output=True, text=True, check=True, timeout=120).stdout
    installed = {line.split("==")[0].lower().replace("-", "_") for line in listed.splitlines()}
    assert {*ROBOT_PACKAGES, "torch", "ros_jazzy_rclpy", "qi", "fer"} <= installed
    assert not installed & {name.lower() for name in (*TRAINING_SIDE, "scikit_image", "socialdqn_referee")}, installed


@pytest.mark.parametrize(("script", "args", "ready"), [
    ("socialdqn_agent", ["-p", "preset:=fast"], "acting with an UNTRAINED network"),
    ("socialdqn_recorder", ["-p", "bag_name:=robot"], "recording"),
    ("hri_perception", ["-p", "detector:=haar_fer"], "perception ready, detector haar_fer"),
    ("pepper_bridge", ["-p", "backend:=sim"], "bridge ready, backend sim"),
], ids=lambda value: value if isinstance(value, str) and "_" in value and ":" not in value else None)
def test_fresh_robot_venv_starts_the_robot_nodes(robot_venv: Path, tmp_path: Path, script: str, args: list[str],
                                                 ready: str) -> None:
    extra = ["-p", f"output_dir:={tmp_path}"] if script == "socialdqn_recorder" else []
    process = NodeProcess(script, [str(robot_venv / "bin" / script), "--ros-args", *args, *extra],
                          clean_env(robot_venv, tmp_path), tmp_path)
    try:
        wait_for(lambda: ready in process.text() or process.process.poll() is not None, 90, f"{script} to start")
        assert ready in process.text(), process.text()
    finally:
        assert process.stop() == 0, process.text()
    if script == "socialdqn_recorder":  # the robot's bag tool reads what its recorder wrote
        bag = next(tmp_path.glob("robot*"))
        info = subprocess.run([str(robot_venv / "bin" / "socialdqn"), "bag-info", str(bag)], capture_output=True,
                              text=True, env=clean_env(robot_venv, tmp_path), timeout=120)
        assert info.returncode == 0 and info.stdout.startswith(f"bag {bag}: 0 messages"), info.stdout + info.stderr
        train = subprocess.run([str(robot_venv / "bin" / "socialdqn"), "train"], capture_output=True, text=True,
                               env=clean_env(robot_venv, tmp_path), timeout=120)
        assert train.returncode == 2 and "socialdqn_agent[training]" in train.stderr, train.stderr
