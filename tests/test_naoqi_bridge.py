"""The pepper_bridge node with ``backend:=naoqi`` as an OS process, driven through the real ROS topics,
against NAOqi stand-in services served by the real ``qi`` in this test process on 127.0.0.1.

Only NAOqi itself is imitated (there is no robot here); the bridge, its qi RPC and ROS are real.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import pytest
from graph import NodeProcess, ros_env, wait_for
from hri_msgs.msg import Gaze
from pepper_bridge.body import JointLimits
from pepper_bridge.social_events import GAZE_STARTS, GAZE_STOPS, PERSON_LEFT
from pepper_bridge.standin import BASE_MOTION, NaoqiStandIn, is_offer
from photos import letterbox
from rcl_interfaces.srv import GetParameters
from rclpy.qos import qos_profile_sensor_data
from ros_probe import RosProbe
from sensor_msgs.msg import Image
from skimage import data
from socialdqn_common import topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import ActionCommand, ActionStatus, FrameSignals, NaoqiExpression
from socialdqn_msgs import msg as wire
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

BIN = Path(sys.executable).parent
DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # the session's own (conftest sets one when none is given)
OTHER_DOMAIN = (DOMAIN + 100) % 200  # bridges started by one test, away from the module's bridge
PASSWORD = "hunter2-not-for-logs"
LIMITS = {**JointLimits.shipped().limits, "HeadYaw": (-0.3, 0.3)}  # the robot reports a narrower range
MOVES = {"angleInterpolation", "setAngles", "run", "say", "track", "setEnabled", "wakeUp", "rest"}  # move or speak


def bridge_argv(url: str, **params: object) -> list[str]:
    argv = [str(BIN / "pepper_bridge"), "--ros-args", "-p", "backend:=naoqi", "-p", f"naoqi_url:={url}",
            "-p", "use_sim_time:=false"]
    for name, value in params.items():
        argv += ["-p", f"{name}:={value}"]
    return argv


class Bridge:
    """One stand-in robot, one bridge process, and the test's ROS side."""

    def __init__(self, tmp: Path, ros: RosProbe, name: str, version: str = "2.5", **params: object) -> None:
        self.tmp = tmp
        self.standin = NaoqiStandIn(version, limits=LIMITS)
        self.url = self.standin.serve()
        env = {**ros_env(ros.domain, tmp / "roslog"), "NAOQI_PASSWORD": PASSWORD}
        self.process = NodeProcess(name, bridge_argv(self.url, **params), env, tmp)
        self.ros = ros
        wait_for(lambda: "bridge ready" in self.process.text() or self.process.process.poll() is not None, 20,
                 "the bridge to start")
        assert self.process.process.poll() is None, self.process.text()
        ros.until(lambda: self.action_pub.get_subscription_count() > 0, "the bridge's action subscription")
        wait_for(lambda: "connected to NAOqi" in self.process.text(), 20, "the bridge to connect and set up")
        assert self.standin.log.of("ALMotion", "wakeUp"), "the bridge did not wake the robot"

    def calls(self, service: str, method: str | None = None) -> list[dict]:
        return self.standin.log.of(service, method)

    @property
    def action_pub(self):
        return self.ros.action_pub


class Ros(RosProbe):
    def __init__(self, domain: int = DOMAIN) -> None:
        super().__init__("naoqi_bridge_test", domain)
        self.domain = domain
        self.action_pub = self.node.create_publisher(wire.ActionCommand, topics.ACTION, 10)
        self.sent = 0
        self.statuses = self.collect(wire.ActionStatus, topics.ACTION_STATUS)
        self.touches = self.collect(Bool, topics.HAND_TOUCH)
        self.looking = self.collect(Bool, topics.LOOKING_AT_ROBOT)

    def send(self, action: str) -> ActionCommand:
        """Publish one action command as the agent does, with an id of its own."""
        self.sent += 1
        command = ActionCommand(id=f"test-{self.sent}", action=action, agent="test")
        self.action_pub.publish(to_message(command))
        return command

    def act(self, action: str, timeout: float = 20.0) -> ActionStatus:
        """Send one action and return its final status (finished, rejected or aborted)."""
        command = self.send(action)

        def final():
            for msg in self.statuses:
                status = from_message(ActionStatus, msg)
                if status.request == command.id and status.state != "started":
                    return status
            return None
        return self.until(final, f"{action} to end", timeout)


@pytest.fixture(scope="module")
def ros():
    probe = Ros()
    yield probe
    probe.close()


@pytest.fixture(scope="module")
def bridge(tmp_path_factory, ros):
    tmp = tmp_path_factory.mktemp("naoqi_bridge")
    bridge = Bridge(tmp, ros, "bridge", offer_window_s=1.5, handshake_min_interval_s=0.0, seed=1,
                    password=PASSWORD)
    yield bridge
    bridge.process.stop()
    bridge.standin.close()


def in_limits(calls: list[dict]) -> None:
    for call in calls:
        names, values = call["args"][0], call["args"][1]
        for name, value in zip(names, values, strict=True):
            for v in value if isinstance(value, list) else [value]:
                low, high = LIMITS[name]
                assert low - 1e-6 <= v <= high + 1e-6, (call, name, v)


def test_each_action_runs_on_naoqi_within_the_limits(bridge, ros):
    for action in ("wait", "look", "wave", "wait", "wait"):
        status = ros.act(action)
        assert status.state == "finished" and status.backend == "naoqi", status
    assert bridge.calls("ALTracker", "track") and bridge.calls("ALTracker", "stopTracker")
    assert bridge.calls("ALTextToSpeech", "say")[0]["args"] == ["Hello"]
    heads = [c for c in bridge.calls("ALMotion", "angleInterpolation") if c["args"][0] == ["HeadYaw", "HeadPitch"]]
    assert heads, "no wait moved the head"
    in_limits(bridge.calls("ALMotion", "angleInterpolation") + bridge.calls("ALMotion", "setAngles"))
    assert not [c for c in bridge.standin.log.calls if c["method"] in BASE_MOTION]
    assert not ros.node.get_publishers_info_by_topic("/cmd_vel")
    assert not bridge.calls("ALMotion", "setExternalCollisionProtectionEnabled")  # protection stays on


def test_handshake_success_needs_a_touch_inside_the_offer_window(bridge, ros):
    bridge.standin.touch_after_offer(2.5)  # the offer takes 2 s: 0.5 s into the 1.5 s window
    touches_before = len(ros.touches)
    success = ros.act("handshake")
    assert success.state == "finished" and success.hand_touch, success
    ros.until(lambda: [m.data for m in ros.touches[touches_before:]] == [True, False], "touch true then false")

    bridge.standin.touch_after_offer(0.5)  # while the arm still comes forward: before the window
    early = ros.act("handshake")
    assert early.state == "finished" and not early.hand_touch, early
    in_limits(bridge.calls("ALMotion", "angleInterpolation") + bridge.calls("ALMotion", "setAngles"))


def test_wave_success_is_someone_looking_at_the_robot(bridge, ros):
    bridge.standin.raise_event(GAZE_STARTS, 7)
    ros.until(lambda: ros.looking and ros.looking[-1].data, "looking_at_robot true")
    seen = len(ros.looking)  # a state: said again while it holds (perception keeps a value for 1 s)
    ros.until(lambda: len(ros.looking) >= seen + 3, "looking_at_robot repeated")
    assert all(m.data for m in ros.looking[seen:])
    assert ros.act("wave").eye_gaze
    bridge.standin.raise_event(GAZE_STARTS, 3)  # the operator looks too, then away: 7 still looks
    time.sleep(0.3)  # qi delivers events on several threads: in this order, as a person's would come
    bridge.standin.raise_event(GAZE_STOPS, 3)
    time.sleep(0.6)
    assert ros.looking[-1].data
    bridge.standin.raise_event(GAZE_STOPS, 7)
    ros.until(lambda: not ros.looking[-1].data, "looking_at_robot false")
    assert not ros.act("wave").eye_gaze
    bridge.standin.raise_event(GAZE_STARTS, 5)
    ros.until(lambda: ros.looking[-1].data, "looking_at_robot true again")
    bridge.standin.raise_event(PERSON_LEFT, 5)  # walked away still looking: no stop event
    ros.until(lambda: not ros.looking[-1].data, "looking_at_robot false once they left")


def test_emergency_stop_stops_motion_and_refuses_actions_until_resume(bridge, ros):
    seen = len(ros.statuses)
    ros.send("handshake")
    ros.until(lambda: any(m.state == "started" for m in ros.statuses[seen:]),
              "the handshake to start")
    kills_before = len(bridge.calls("ALMotion", "killAll"))
    answer = ros.call(Trigger, topics.EMERGENCY_STOP)
    assert answer.success and answer.message == "all motion stopped, arms to rest"
    ros.until(lambda: any(m.state == "aborted" for m in ros.statuses[seen:]),
              "the handshake to be aborted")
    kills = bridge.calls("ALMotion", "killAll")[kills_before:]
    rest = bridge.calls("ALMotion", "setAngles")[-1]
    assert kills and rest["t"] > kills[-1]["t"]  # killed, then the stop's own rest pose
    assert "RShoulderPitch" in rest["args"][0] and "LShoulderPitch" in rest["args"][0]
    refused = ros.act("wave")
    assert refused.state == "rejected" and "emergency stop" in refused.detail
    resume = subprocess.run([BIN / "pepper_trigger", topics.RESUME], env=ros_env(DOMAIN, bridge.tmp),
                            capture_output=True, text=True, timeout=60)  # the by-hand way, without the ros2 CLI
    assert resume.returncode == 0 and "ok: commands accepted again" in resume.stdout, resume
    assert ros.act("look").state == "finished"


def test_after_the_emergency_stop_returned_nothing_moves_until_resume(bridge, ros):
    """The stand-in starts motion commands 1 s after they arrive (a busy robot, a slow link), so the stop's
    first killAll comes before the handshake's offer has started. By the time the service answers the
    offer must be killed all the same, and no motion command may reach NAOqi afterwards."""
    offered = threading.Event()

    def on_call(call: dict) -> None:
        if is_offer(call):
            offered.set()
    bridge.standin.log.listeners.append(on_call)
    motion = bridge.standin.motion
    motion.delay_s = 1.0
    try:
        ros.send("handshake")
        assert offered.wait(20), "the handshake's offer never reached NAOqi"
        answer = ros.call(Trigger, topics.EMERGENCY_STOP)
        answered = time.monotonic()
        moving = motion.moving()
        assert answer.success, answer.message
        assert not moving, "the offer NAOqi started after the stop's first killAll was still moving"
        time.sleep(1.5)  # long enough for anything the bridge still sent to arrive and start
        after = [c for c in bridge.standin.log.calls if c["t"] > answered and c["method"] in MOVES]
        assert not after and not motion.moving(), after
    finally:
        motion.delay_s = 0.0
        bridge.standin.log.listeners.remove(on_call)
        assert ros.call(Trigger, topics.RESUME).success
    assert ros.act("wait").state == "finished"


def test_a_robot_without_altracker_looks_by_pointing_the_head_at_perceptions_face(tmp_path):
    """NAOqi 2.5 settings (look_mode tracker) on a robot that serves no ALTracker: the fallback found at
    connection time must point the head at the face perception reports."""
    ros = Ros(OTHER_DOMAIN)
    bridge = Bridge(tmp_path, ros, "notracker", version="2.9")
    try:
        assert "ALTracker is not served" in bridge.process.text()
        signals = ros.node.create_publisher(wire.FrameSignals, topics.FRAME_SIGNALS, 50)
        ros.until(lambda: signals.get_subscription_count() > 0, "the bridge's frame-signals subscription")
        face = FrameSignals(stamp_ns=1, face_id="f1", expression="neutral", roi=[40, 60, 40, 40], image_width=320,
                            image_height=240)  # left of the image centre and above it
        timer = ros.node.create_timer(0.05, lambda: signals.publish(to_message(face)))
        status = ros.act("look")
        ros.node.destroy_timer(timer)
        assert status.state == "finished" and "head pointing" in status.detail, status
        heads = [c for c in bridge.calls("ALMotion", "setAngles") if c["args"][0] == ["HeadYaw", "HeadPitch"]]
        # yaw 0.3125 x 56.3 deg = 0.307 rad, pitch -0.1667 x 43.7 deg = -0.127 rad, 60 % of each at first
        assert heads and heads[0]["args"][1] == [pytest.approx(0.1842, abs=1e-3), pytest.approx(-0.0763, abs=1e-3)]
        assert not bridge.calls("ALTracker")
    finally:
        bridge.process.stop()
        bridge.standin.close()
        ros.close()


def test_a_dropped_naoqi_connection_is_survived(bridge, ros):
    bridge.standin.close()
    wait_for(lambda: "connection lost" in bridge.process.text(), 20, "the bridge to notice the drop")
    refused = ros.act("wait")
    assert refused.state == "rejected" and "not connected" in refused.detail
    unreachable = ros.call(Trigger, topics.EMERGENCY_STOP)  # an honest answer: the bridge could not stop it
    assert not unreachable.success and "not connected" in unreachable.message, unreachable
    wait_for(lambda: bridge.process.text().count("unreachable") >= 2, 20, "reconnection attempts")
    bridge.standin = NaoqiStandIn(limits=LIMITS)
    bridge.standin.serve(bridge.url)
    wait_for(lambda: bridge.process.text().count("connected to NAOqi") == 2, 30, "the bridge to reconnect")
    # the stop still holds: neither Autonomous Life's state nor wakeUp moves the robot on the new session
    assert not bridge.calls("ALMotion", "wakeUp") and not bridge.calls("ALAutonomousLife", "setState")
    assert ros.call(Trigger, topics.RESUME).success
    assert ros.act("wait").state == "finished"
    assert bridge.calls("ALAutonomousLife", "setState")[0]["args"] == ["disabled"]  # by the first action
    assert bridge.standin.log.of("ALMotion", "wakeUp")  # the robot woken again on the new session
    assert bridge.process.process.poll() is None


def test_the_password_is_neither_logged_nor_readable_as_a_parameter(bridge, ros):
    request = GetParameters.Request(names=["password"])
    answer = ros.call(GetParameters, "/pepper_bridge/get_parameters", request)
    assert answer.values[0].string_value == ""
    assert PASSWORD not in bridge.process.text()


def test_naoqi_29_endpoint_retries_without_showing_the_password(tmp_path):
    """A tcps endpoint with nothing behind it: the bridge retries with backoff and never logs the password."""
    env = {**ros_env(OTHER_DOMAIN, tmp_path / "roslog"), "NAOQI_PASSWORD": PASSWORD}
    argv = [str(BIN / "pepper_bridge"), "--ros-args", "-p", "backend:=naoqi", "-p", "robot_ip:=127.0.0.1",
            "-p", "naoqi_version:=2.9", "-p", "use_sim_time:=false"]
    process = NodeProcess("bridge29", argv, env, tmp_path)
    try:
        wait_for(lambda: process.text().count("unreachable") >= 2, 30, "two connection attempts")
        assert "tcps://127.0.0.1:9503" in process.text() and "look head_pointing" in process.text()
        assert PASSWORD not in process.text()
    finally:
        assert process.stop() == 0


def test_safety_settings_are_opt_in_and_restored_on_exit(tmp_path):
    """Collision protection off only by request and back on at exit; the watchdog rests an idle robot;
    handshakes are rate limited; exit rests the robot and restores autonomous life."""
    ros = Ros(OTHER_DOMAIN)
    expressions = ros.collect(wire.NaoqiExpression, topics.NAOQI_EXPRESSION)
    bridge = Bridge(tmp_path, ros, "optin", disable_arm_collision_protection=True, idle_rest_s=1.5,
                    handshake_min_interval_s=60.0, offer_window_s=1.0, gaze_source="perception",
                    face_characteristics=True, face_characteristics_period_s=0.2)
    try:
        bridge.standin.memory.data["PeoplePerception/PeopleList"] = [42]  # NAOqi sees person 42
        ros.until(lambda: expressions, "ALFaceCharacteristics' estimate on /pepper/face_expression")
        estimate = from_message(NaoqiExpression, expressions[-1])
        assert estimate.person_id == 42 and estimate.properties == pytest.approx([0.1, 0.8, 0.05, 0.03, 0.02])
        gazing = ros.node.create_publisher(Gaze, topics.GAZING, 50)
        ros.until(lambda: gazing.get_subscription_count() > 0, "the bridge's gazing subscription")
        # a gaze between two people is not mutual gaze with the robot
        timer = ros.node.create_timer(0.1, lambda: gazing.publish(Gaze(sender="fab12", receiver="fcd34")))
        assert not ros.act("wave").eye_gaze
        ros.node.destroy_timer(timer)
        # perception publishes, per frame, that face fab12 looks at the robot (the empty receiver)
        timer = ros.node.create_timer(0.1, lambda: gazing.publish(Gaze(sender="fab12", receiver="")))
        assert ros.act("wave").eye_gaze
        ros.node.destroy_timer(timer)
        (off,) = bridge.calls("ALMotion", "setExternalCollisionProtectionEnabled")
        assert off["args"] == ["Arms", False]
        assert bridge.calls("ALAutonomousLife", "setState")[0]["args"] == ["disabled"]
        # the wave ends with the left arm's rest; the whole rest pose after it can only be the watchdog's (it
        # may also have rested the robot before the wave, while the test set up)
        wait_for(lambda: {"HeadYaw", "LShoulderPitch", "RShoulderPitch"}
                 <= set(bridge.calls("ALMotion", "setAngles")[-1]["args"][0]), 10,
                 "the watchdog's rest pose after 1.5 s idle")
        assert "watchdog" in bridge.process.text()
        assert ros.act("handshake").state == "finished"
        limited = ros.act("handshake")
        assert limited.state == "rejected" and "rate limit" in limited.detail
        assert bridge.process.stop(signal.SIGINT) == 0
        on = bridge.calls("ALMotion", "setExternalCollisionProtectionEnabled")[-1]
        assert on["args"] == ["Arms", True]
        assert bridge.calls("ALMotion", "rest")
        assert bridge.calls("ALAutonomousLife", "setState")[-1]["args"] == ["solitary"]
    finally:
        bridge.process.stop()
        bridge.standin.close()
        ros.close()


def test_unknown_action_and_backend_errors_are_reported(bridge, ros):
    ros.action_pub.publish(wire.ActionCommand(id="t-0", action="dance", agent="test"))
    wait_for(lambda: "action_command.action must be one of" in bridge.process.text(), 10,
             "the bridge to log the bad action")
    assert bridge.process.process.poll() is None


@pytest.mark.parametrize("resolution", ["qvga", "vga"])
def test_naoqi_camera_publishes_the_top_camera_as_naoqi_driver2_would(tmp_path, resolution):
    """qvga is naoqi_driver2's size; vga is the robot params file's, which the stand-in serves as the robot
    does: the same 640x480 scene, averaged down for a kQVGA subscriber."""
    standin = NaoqiStandIn()
    url = standin.serve()
    standin.video.frame = letterbox(data.astronaut(), 640, 480)
    expected = {"qvga": (1, cv2.resize(standin.video.frame, (320, 240), interpolation=cv2.INTER_AREA)),
                "vga": (2, standin.video.frame)}
    mode_id, pixels = expected[resolution]
    ros = Ros(OTHER_DOMAIN)
    images = ros.collect(Image, topics.CAMERA, qos_profile_sensor_data)
    argv = [str(BIN / "naoqi_camera"), "--ros-args", "-p", f"naoqi_url:={url}"]
    if resolution != "qvga":
        argv += ["-p", f"resolution:={resolution}"]
    process = NodeProcess("naoqi_camera", argv, ros_env(OTHER_DOMAIN, tmp_path / "roslog"), tmp_path)
    try:
        ros.until(lambda: len(images) >= 3, "three camera images")
        image = images[-1]
        width, height = pixels.shape[1], pixels.shape[0]
        assert (image.width, image.height, image.encoding, image.step) == (width, height, "rgb8", width * 3)
        assert image.header.frame_id == "CameraTop_optical_frame"
        assert bytes(image.data) == pixels.tobytes()
        (subscribe,) = standin.log.of("ALVideoDevice", "subscribeCamera")
        assert subscribe["args"][1:] == [0, mode_id, 11, 10]  # top camera, kQVGA (1) or kVGA (2), kRGB, 10 fps
        assert process.stop() == 0
        assert standin.log.of("ALVideoDevice", "unsubscribe")  # NAOqi allows 6 subscriptions per name
    finally:
        process.stop()
        standin.close()
        ros.close()


@pytest.mark.parametrize(("param", "reason"), [
    ("autonomous_life:=Disabled", "autonomous_life must be one of"),  # NAOqi refused it at every connection
    ("idle_rest_s:=0.0", "idle_rest_s must be > 0"),
    ("face_characteristics_period_s:=0.0", "face_characteristics_period_s must be > 0"),
    ("action_timeout_s:=0.0", "action_timeout_s must be > 0"),  # every command aborted at once
    ("password:=1.50", "the password was read as a number"),  # as 1.5: refused, and never printed
])
def test_bad_bridge_parameters_are_one_line_at_startup(tmp_path, param: str, reason: str) -> None:
    argv = [str(BIN / "pepper_bridge"), "--ros-args", "-p", "backend:=naoqi", "-p", param]
    if not param.startswith("password"):
        argv += ["-p", "robot_ip:=127.0.0.1"]
    result = subprocess.run(argv, cwd=tmp_path, env=ros_env(OTHER_DOMAIN, tmp_path / "roslog"), capture_output=True,
                            text=True, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "[FATAL]" in result.stderr and reason in result.stderr and "Traceback" not in result.stderr
    assert "1.5" not in result.stdout + result.stderr
