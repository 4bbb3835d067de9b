"""Each src/<pkg> is an ament_python package that colcon builds as on a robot laptop."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("socialdqn_common", "sim_human", "socialdqn_agent", "socialdqn_data", "socialdqn_referee", "hri_perception",
            "pepper_bridge")


@pytest.mark.parametrize("name", PACKAGES)
def test_package_metadata(name: str) -> None:
    folder = ROOT / "src" / name
    manifest = ET.parse(folder / "package.xml").getroot()
    assert manifest.get("format") == "3"
    assert manifest.findtext("name") == name
    assert manifest.find("export/build_type").text == "ament_python"
    assert (folder / "resource" / name).is_file() and (folder / name / "__init__.py").is_file()
    setup = (folder / "setup.py").read_text()
    assert "rclpy" not in setup and "ros-jazzy" not in setup  # metadata never forces the pip ROS wheels
    assert f"$base/lib/{name}" in (folder / "setup.cfg").read_text()


@pytest.mark.skipif(shutil.which("colcon", path=str(Path(sys.executable).parent)) is None,
                    reason="colcon is not installed in this environment")
def test_colcon_builds_the_workspace(tmp_path: Path) -> None:
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    result = subprocess.run(
        [colcon, "--log-base", str(tmp_path / "log"), "build",
         "--base-paths", str(ROOT / "msg_defs"), str(ROOT / "src"),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
         "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
        # the pip wheels' ament index is found through AMENT_PREFIX_PATH (a sourced apt Jazzy sets it)
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
             "AMENT_PREFIX_PATH": os.pathsep.join(filter(None, (sys.prefix, os.environ.get("AMENT_PREFIX_PATH"))))},
    )
    assert result.returncode == 0, result.stdout + result.stderr
    install = tmp_path / "install"
    for name in ("socialdqn_msgs", "hri_msgs"):  # the interface packages of msg_defs/
        assert list((install / name).rglob(f"{name}/msg/_*.py")), name
    for name in PACKAGES:
        assert (install / name / "share" / "ament_index" / "resource_index" / "packages" / name).is_file()
        assert (install / name / "share" / name / "package.xml").is_file()
    assert (install / "socialdqn_agent" / "lib" / "socialdqn_agent" / "socialdqn").is_file()
    tables = list((install / "sim_human").rglob("engaged_hri_probabilities.csv"))
    presets = list((install / "socialdqn_agent").rglob("presets/paper.yaml"))
    assert len(tables) == 3 and presets
    # the robot side's data and the referee page ship inside the installed packages too
    assert list((install / "pepper_bridge").rglob("pepper_bridge/data/pepper.yaml"))
    assert list((install / "socialdqn_referee").rglob("socialdqn_referee/web/index.html"))
    for script in ("pepper_bridge", "naoqi_standin", "naoqi_camera", "pepper_trigger"):
        assert (install / "pepper_bridge" / "lib" / "pepper_bridge" / script).is_file(), script
    assert (install / "hri_perception" / "lib" / "hri_perception" / "camera_publisher").is_file()


# Each package imports only packages of a lower layer (or its own): the shared vocabulary at the bottom,
# the agent and its learning at the top.
LAYERS = {"socialdqn_common": 0, "sim_human": 1, "hri_perception": 1, "pepper_bridge": 1, "socialdqn_data": 2,
          "socialdqn_agent": 3, "socialdqn_referee": 4}


def imported_packages(folder: Path) -> set[str]:
    found = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module.split(".")[0])
    return found & set(LAYERS)


@pytest.mark.parametrize("name", sorted(LAYERS))
def test_no_package_imports_a_higher_one(name: str) -> None:
    upward = {other for other in imported_packages(ROOT / "src" / name / name) - {name}
              if LAYERS[other] >= LAYERS[name]}
    assert not upward, f"{name} imports {sorted(upward)}"
