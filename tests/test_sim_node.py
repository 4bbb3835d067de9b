"""The sim_human node as its own OS process: its camera in either of Pepper's top-camera modes."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from graph import NodeProcess, ros_env, wait_for
from ros_probe import RosProbe
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_msgs import msg as wire

BIN = Path(sys.executable).parent
DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # the caller's (make test's) domain; conftest sets one otherwise


def sim_human(tmp_path: Path, *params: str) -> NodeProcess:
    argv = [str(BIN / "sim_human"), "--ros-args", "-p", "rate:=5.0", "-p", "camera_style:=flat"]
    for param in params:
        argv += ["-p", param]
    return NodeProcess("sim_human", argv, ros_env(DOMAIN, tmp_path / "roslog"), tmp_path)


@pytest.mark.parametrize(("resolution", "size"), [("qvga", (320, 240)), ("vga", (640, 480))])
def test_the_simulated_camera_publishes_the_chosen_mode(tmp_path: Path, resolution: str, size: tuple) -> None:
    """``resolution: vga`` is the robot's perception mode (docs/robot.md); the room and person scale with it.
    With ``face_labels: recall`` faces are labelled as the detector finds them in that mode, and every
    ground truth names the style and the rule, for the bags."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        ros = RosProbe("sim_camera_test", DOMAIN)
        node = sim_human(tmp_path, f"resolution:={resolution}", "face_labels:=recall")
        try:
            images = ros.collect(Image, topics.CAMERA)
            truths = ros.collect(wire.GroundTruth, topics.SIM_GROUND_TRUTH)
            ros.until(lambda: images and truths, f"a {resolution} camera image and its ground truth", timeout=30.0)
            first = images[0]
            assert (first.width, first.height, first.encoding, first.step) == (*size, "mono8", size[0])
            assert len(first.data) == size[0] * size[1]
            assert (truths[0].camera_style, truths[0].face_labels) == ("flat", "recall")
            assert f"camera 10 Hz {size[0]}x{size[1]} mono8" in node.text()
            assert f"face_labels recall ({resolution})" in node.text()
        finally:
            node.stop()
            ros.close()


def test_an_unknown_camera_mode_is_refused_with_the_choices(tmp_path: Path) -> None:
    node = sim_human(tmp_path, "resolution:=svga")
    wait_for(lambda: node.process.poll() is not None, 30, "sim_human to refuse the mode and exit")
    assert node.stop() != 0
    assert "resolution must be one of ('qvga', 'vga'), not 'svga'" in node.text()


def test_an_unknown_face_labelling_rule_is_refused_with_the_choices(tmp_path: Path) -> None:
    node = sim_human(tmp_path, "face_labels:=haar")
    wait_for(lambda: node.process.poll() is not None, 30, "sim_human to refuse the rule and exit")
    assert node.stop() != 0
    assert "face_labels must be one of ('distance', 'recall'), not 'haar'" in node.text()
