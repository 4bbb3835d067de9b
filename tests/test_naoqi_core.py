"""The naoqi backend's core against NAOqi stand-in services served by the real ``qi`` on 127.0.0.1.

No ROS here: the qi link (reconnection, 2.9 authentication, redaction), the body's safety layer
(joint clamping, the robot's own limits, cancellation, the motion gate the emergency stop closes),
the hand-overs between the qi and worker threads, and the four actions' NAOqi calls.
"""

from __future__ import annotations

import math
import random
import threading
import time

import numpy as np
import pytest
from pepper_bridge.body import Cancelled, JointLimits, MotionGate, NaoqiBody, Stopped, choreography, halt
from pepper_bridge.choreography import Choreographer, Options, face_bearing
from pepper_bridge.naoqi_link import AuthenticatorFactory, Backoff, NaoqiLink, NotConnected, naoqi_url
from pepper_bridge.social_events import (
    HAND_KEYS,
    TOUCH_CHANGED,
    SocialEvents,
    TouchReport,
    is_right_hand_touch,
    right_hand_changes,
)
from pepper_bridge.standin import BASE_MOTION, AnimationPlayer, NaoqiStandIn


def joint_values(call: dict) -> list[tuple[str, float]]:
    names, values = call["args"][0], call["args"][1]
    pairs = []
    for name, value in zip(names, values, strict=True):
        for v in value if isinstance(value, list) else [value]:
            pairs.append((name, v))
    return pairs


class Rig:
    def __init__(self, version: str = "2.5", limits: dict | None = None) -> None:
        self.standin = NaoqiStandIn(version, limits=limits)
        self.url = self.standin.serve()
        self.events = SocialEvents()
        self.logs: list[tuple[str, str]] = []
        self.link = NaoqiLink(self.url, "nao", "", list(HAND_KEYS), self.on_event, lambda: None,
                              lambda level, message: self.logs.append((level, message)), Backoff(0.1, 0.5))
        self.link.start()
        assert self.link.connected.wait(10), self.logs
        shipped = JointLimits.shipped()
        motion = self.link.service("ALMotion")
        self.limits = shipped.narrowed({joint: motion.getLimits(joint)[0][:2] for joint in shipped.limits})
        self.gate = MotionGate()
        self.cancel = threading.Event()
        self.warnings: list[str] = []
        self.body = NaoqiBody(self.link.service, self.limits, self.gate, 0, self.cancel, warn=self.warnings.append)
        self.choreographer = Choreographer(self.body, self.events, Options(offer_window_s=1.0), rng=random.Random(3))

    def on_event(self, key: str, value) -> None:  # as the naoqi backend feeds its events
        for sensor, pressed in right_hand_changes(key, value):
            self.events.touch(sensor, pressed)

    def calls(self, service: str, method: str | None = None) -> list[dict]:
        return self.standin.log.of(service, method)

    def close(self) -> None:
        self.link.close()
        self.standin.close()


@pytest.fixture
def rig():
    rig = Rig()
    yield rig
    rig.close()


def test_endpoints_by_version():
    assert naoqi_url("10.0.0.5", "2.5") == "tcp://10.0.0.5:9559"
    assert naoqi_url("10.0.0.5", "2.9") == "tcps://10.0.0.5:9503"
    assert naoqi_url("10.0.0.5", "2.9", "tcp://127.0.0.1:1") == "tcp://127.0.0.1:1"
    with pytest.raises(ValueError, match="naoqi_version"):
        naoqi_url("10.0.0.5", "3.0")


def test_authenticator_sends_the_credentials_and_never_shows_them():
    factory = AuthenticatorFactory("nao", "hunter2")
    assert factory.newAuthenticator().initialAuthData() == {"user": "nao", "token": "hunter2"}
    assert "hunter2" not in repr(factory)


def test_backoff_doubles_up_to_its_cap_and_resets():
    backoff = Backoff(0.5, 3.0)
    assert [backoff.next() for _ in range(5)] == [0.5, 1.0, 2.0, 3.0, 3.0]
    backoff.reset()
    assert backoff.next() == 0.5


def test_touch_events_of_the_right_hand_only():
    assert is_right_hand_touch("HandRightBackTouched", 1.0)
    assert not is_right_hand_touch("HandRightBackTouched", 0.0)  # released
    assert not is_right_hand_touch("HandLeftBackTouched", 1.0)
    assert is_right_hand_touch(TOUCH_CHANGED, [["Head", False], ["RArm", True]])
    assert not is_right_hand_touch(TOUCH_CHANGED, [["RArm", False]])
    assert not is_right_hand_touch(TOUCH_CHANGED, "garbage")


def test_looking_at_the_robot_is_kept_per_person_and_forgotten_at_a_reconnection():
    """The operator (person 3) looking away must not end the participant's (7) gaze; a stop lost while
    the link was down must not leave every later wave looked at."""
    now = [0.0]
    events = SocialEvents(clock=lambda: now[0])
    assert events.set_looking(True, 7) and events.set_looking(True, 3)
    assert events.set_looking(False, 3) and events.looking  # 7 still looks
    assert not events.set_looking(False, 7) and not events.looking
    events.set_looking(True, 7)
    events.forget_states()  # reconnected: 7's stop may have been sent meanwhile
    now[0] = 90.0
    assert not events.looking and not events.gazed_between(80.0, 100.0)  # the gaze at 0 s is before the wave
    assert events.gazed_between(0.0, 1.0)


def test_face_bearing_from_the_camera_field_of_view():
    yaw, pitch = face_bearing([0, 0, 0, 0], 320, 240, 56.3, 43.7)  # the top-left corner
    assert yaw == pytest.approx(0.4913, abs=1e-3) and pitch == pytest.approx(-0.3814, abs=1e-3)
    assert face_bearing([150, 110, 20, 20], 320, 240, 56.3, 43.7) == (pytest.approx(0.0), pytest.approx(0.0))


def test_joint_targets_are_clamped_to_the_robots_own_limits():
    rig = Rig(limits={**JointLimits.shipped().limits, "HeadYaw": (-0.3, 0.3)})
    try:
        rig.body.interpolate({"HeadYaw": ([0.7], [-0.4]), "HeadPitch": ([0.7], [-2.0])})
        rig.body.set_angles({"RHand": 1.5}, speed=0.9)
        (call,) = rig.calls("ALMotion", "angleInterpolation")
        assert call["args"][1] == [[pytest.approx(-0.3)], [pytest.approx(-0.7069)]]
        (set_call,) = rig.calls("ALMotion", "setAngles")
        assert set_call["args"][1] == [pytest.approx(0.98)] and set_call["args"][2] == pytest.approx(0.3)
        assert len(rig.warnings) == 3 and "clamped" in rig.warnings[0]
        with pytest.raises(ValueError, match="not one the bridge may move"):
            rig.body.set_angles({"LegJoint": 0.0}, 0.1)
    finally:
        rig.close()


def test_each_action_makes_the_reference_calls_within_the_limits(rig):
    for action in ("wait", "look", "wave", "reset"):
        rig.choreographer.run(action)
    assert {c["method"] for c in rig.calls("ALTracker")} == {"registerTarget", "track", "stopTracker",
                                                            "unregisterAllTargets"}
    assert rig.calls("ALBasicAwareness", "setEngagementMode")[0]["args"] == ["FullyEngaged"]
    assert rig.calls("ALTextToSpeech", "say")[0]["args"] == ["Hello"]
    wave = [c for c in rig.calls("ALMotion", "angleInterpolation") if "LElbowRoll" in c["args"][0]]
    assert len(wave) == 1 and wave[0]["args"][2][0] == [1.0, 1.5, 2.0, 2.5]
    limits = choreography()["joint_limits"]
    for call in rig.calls("ALMotion", "angleInterpolation") + rig.calls("ALMotion", "setAngles"):
        for name, value in joint_values(call):
            assert limits[name][0] - 1e-6 <= value <= limits[name][1] + 1e-6, (name, value)  # float32 on the wire
    for call in rig.calls("ALMotion", "setAngles"):
        assert call["args"][2] <= 0.3 + 1e-6
    assert not [c for c in rig.standin.log.calls if c["method"] in BASE_MOTION]


def test_wave_can_be_the_stock_animation_with_an_optional_greeting(rig, monkeypatch):
    monkeypatch.setattr(AnimationPlayer, "DURATION_S", 0.2)
    silent = Choreographer(rig.body, rig.events, Options(wave_style="animation", greeting=""))
    silent.run("wave")
    assert rig.calls("ALAnimationPlayer", "run")[0]["args"] == ["animations/Stand/Gestures/Hey_1"]
    assert not rig.calls("ALTextToSpeech", "say")
    assert not [c for c in rig.calls("ALMotion", "angleInterpolation") if "LElbowRoll" in c["args"][0]]


def test_handshake_succeeds_only_on_a_touch_inside_the_offer_window(rig):
    rig.standin.touch_after_offer(2.4)  # the offer takes 2 s
    outcome = rig.choreographer.run("handshake")
    assert outcome.hand_touch and outcome.detail.startswith("touched after 0.")  # 0.4 s into the window
    offer = rig.calls("ALMotion", "angleInterpolation")[0]
    assert offer["args"][0] == ["RHand", "RShoulderPitch"] and offer["args"][1] == [[0.98], [pytest.approx(-0.2058)]]
    assert rig.calls("ALMotion", "setAngles")[0]["args"][1] == [0.5]  # the grip, then the shake and the rest

    rig.standin.touch_after_offer(0.5, HAND_KEYS[1], release_after_s=0.3)  # a bump while the arm still moves
    early = rig.choreographer.run("handshake")
    assert not early.hand_touch
    rig.standin.touch_after_offer(0.5, HAND_KEYS[1], release_after_s=None)  # grabbed while the arm moves, held
    held = rig.choreographer.run("handshake")
    assert held.hand_touch and held.detail.startswith("touched after 0.0")  # at the window's start
    rig.standin.raise_event(HAND_KEYS[1], 0.0)  # let go
    late_start = time.monotonic()
    late = rig.choreographer.run("handshake")
    rig.standin.raise_event(HAND_KEYS[2], 1.0)  # after the window closed
    assert not late.hand_touch and time.monotonic() - late_start == pytest.approx(3.0, abs=0.5)
    rests = [c for c in rig.calls("ALMotion", "setAngles") if c["args"][0][0] == "RShoulderPitch"]
    assert len(rests) == 4 and all(c["args"][2] == pytest.approx(0.1) for c in rests)


def test_a_cancel_cuts_a_blocking_motion_short(rig):
    threading.Timer(0.3, rig.cancel.set).start()
    start = time.monotonic()
    with pytest.raises(Cancelled):
        rig.choreographer.run("wave")
    assert time.monotonic() - start < 1.0
    assert rig.calls("ALMotion", "killTasksUsingResources")


def test_a_stop_between_the_cancel_check_and_the_call_keeps_the_call_from_naoqi(rig):
    """The stop lands while ``set_angles`` prepares its call (inside its clamp warning, after the cancel
    check has passed); the job's cancel is never set, as for a job taken off the queue just as the stop
    came. The gate alone must keep the call from the robot."""
    body = NaoqiBody(rig.link.service, rig.limits, rig.gate, 0, threading.Event(), warn=lambda _: rig.gate.close())
    with pytest.raises(Stopped):
        body.set_angles({"RHand": 1.5}, 0.1)  # beyond RHand's 0.98: clamped, so warned
    assert not rig.calls("ALMotion", "setAngles")


def test_work_queued_before_a_stop_never_moves_the_robot_after_the_resume(rig):
    rig.gate.close()
    rig.gate.open()  # the resume: epoch 1
    rig.gate.open()  # a resume without a stop starts no new epoch
    with pytest.raises(Stopped):
        rig.body.set_angles({"HeadYaw": 0.1}, 0.1)  # the rig's body is of epoch 0
    NaoqiBody(rig.link.service, rig.limits, rig.gate, 1, threading.Event()).set_angles({"HeadYaw": 0.1}, 0.1)
    (call,) = rig.calls("ALMotion", "setAngles")
    assert call["args"][0] == ["HeadYaw"] and call["args"][1] == [pytest.approx(0.1)]


def test_halt_also_kills_a_motion_naoqi_starts_after_the_first_kill(rig):
    """The stand-in starts motions 0.5 s after they arrive: a ``killAll`` sent meanwhile finds nothing to
    kill, and the interpolation would then run its 2 s to HeadYaw 0.25."""
    rig.standin.motion.delay_s = 0.5
    worker = threading.Thread(target=rig.body.interpolate, args=({"HeadYaw": ([2.0], [0.25])},))
    worker.start()
    deadline = time.monotonic() + 5
    while not rig.calls("ALMotion", "angleInterpolation") and time.monotonic() < deadline:
        time.sleep(0.01)
    unanswered = rig.gate.close()
    assert len(unanswered) == 1  # the interpolation: sent, not answered
    assert halt(rig.link.service("ALMotion"), unanswered) == []
    assert not rig.standin.motion.moving()
    (arrived,) = rig.calls("ALMotion", "angleInterpolation")
    kills = rig.calls("ALMotion", "killAll")
    assert kills[0]["t"] < arrived["t"] + 0.5 < kills[-1]["t"]  # one kill before it started, one after
    worker.join(5)
    assert rig.link.service("ALMotion").getAngles(["HeadYaw"], True) == [0.0]  # never reached 0.25


def test_halt_reports_a_motion_call_naoqi_never_answered(rig):
    rig.standin.motion.delay_s = 1.0
    motion = rig.link.service("ALMotion")
    future = rig.gate.send(0, motion.setAngles, ["HeadYaw"], [0.2], 0.1)
    start = time.monotonic()
    (late,) = halt(motion, rig.gate.close(), timeout_s=0.3)
    assert late is future and 0.3 <= time.monotonic() - start < 0.9


def test_a_touch_as_the_action_ends_is_announced_before_the_release_or_not_at_all():
    announced: list[bool] = []
    report = TouchReport(announced.append)
    report.touch()
    report.touch()  # the same touch seen by two sensors: one announcement
    report.end()
    report.touch()  # after the end: the topic stays at False
    report.end()
    assert announced == [True, False]
    untouched: list[bool] = []
    quiet = TouchReport(untouched.append)
    quiet.end()
    quiet.touch()
    assert untouched == []


def test_narrowed_limits_are_a_new_table_and_the_one_in_use_never_changes():
    """A reconnection hands the worker a whole new table; the one a running job clamps with stays as it was."""
    in_use = JointLimits({"HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.7069, 0.637)})
    robot = in_use.narrowed({"HeadYaw": (-0.3, 0.3), "HeadPitch": (-1.0, 1.0)})
    assert dict(robot.limits) == {"HeadYaw": (-0.3, 0.3), "HeadPitch": (-0.7069, 0.637)}
    assert dict(in_use.limits) == {"HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.7069, 0.637)}
    with pytest.raises(TypeError):
        in_use.limits["HeadYaw"] = (0.0, 0.0)


def test_look_on_naoqi_29_points_the_head_at_perceptions_face():
    rig = Rig(version="2.9")
    try:
        assert not rig.link.has_service("ALTracker")
        face = ([40, 60, 40, 40], 320, 240, 1.0)  # left of centre and above it; one box, never a newer one
        chor = Choreographer(rig.body, rig.events, Options(look_mode="head_pointing"), lambda: face)
        outcome = chor.run("look")
        targets = rig.calls("ALMotion", "setAngles")
        # the box is used once: applied every 0.1 s, its offset drove the head on to its joint limit
        assert len(targets) == 1 and outcome.detail == "head pointing, 1 corrections"
        yaw, pitch = targets[0]["args"][1]
        yaw_off, pitch_off = face_bearing(*face[:3], Options().camera_hfov_deg, Options().camera_vfov_deg)
        assert (yaw, pitch) == pytest.approx((0.6 * yaw_off, 0.6 * pitch_off))  # from a head at 0, 0
        assert yaw > 0.15 and pitch < -0.03 and targets[0]["args"][2] == pytest.approx(0.15)
    finally:
        rig.close()


def test_head_pointing_settles_on_a_person_without_overshooting():
    """Perception's boxes come a frame late, as on the robot (a person 0.3 rad to the left): each box is
    read against where the head was when its frame was taken, so the head comes to the person and never
    passes them. Read against the head's angle on arrival, the same boxes took it to 0.43 rad and back."""
    rig = Rig("2.9")
    try:
        hfov = math.radians(Options().camera_hfov_deg)
        frames: list[tuple[float, float]] = []  # (when taken, head yaw then)

        def a_frame_late() -> tuple[list[int], int, int, float] | None:
            frames.append((time.monotonic(), rig.body.head_angles()[0]))
            if len(frames) < 2:
                return None
            taken, yaw = frames[-2]  # the box of the frame before this one
            centre = 320 * (0.5 - (0.3 - yaw) / hfov)  # where the person was in that frame
            return [round(centre) - 20, 100, 40, 40], 320, 240, taken

        Choreographer(rig.body, rig.events, Options(look_mode="head_pointing"), a_frame_late).run("look")
        yaws = [call["args"][1][0] for call in rig.calls("ALMotion", "setAngles") if call["args"][0][0] == "HeadYaw"]
        assert len(yaws) >= 5 and max(yaws) <= 0.3 + 0.01 and yaws[-1] == pytest.approx(0.3, abs=0.01)
    finally:
        rig.close()


def test_the_link_survives_a_dropped_connection_and_reconnects(rig):
    rig.standin.close()
    with pytest.raises(NotConnected):
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            rig.link.service("ALMotion").setAngles(["HeadYaw"], [0.0], 0.1)
            time.sleep(0.1)
    assert not rig.link.connected.is_set() and rig.link.drops == 1
    deadline = time.monotonic() + 10
    while sum("unreachable" in m for _, m in rig.logs) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)  # retried with backoff while the robot is away
    standin = NaoqiStandIn()
    standin.serve(rig.url)  # the robot comes back on the same address
    try:
        assert rig.link.connected.wait(10), rig.logs
        rig.link.service("ALMotion").setAngles(["HeadYaw"], [0.0], 0.1)
        assert standin.log.of("ALMotion", "setAngles")
        assert sum("unreachable" in m for _, m in rig.logs) >= 2 and any("lost" in m for _, m in rig.logs)
        rig.standin.raise_event = standin.raise_event
        standin.raise_event(HAND_KEYS[0], 1.0)  # events re-subscribed on the new session
        deadline = time.monotonic() + 5
        while not rig.events.touches and time.monotonic() < deadline:
            time.sleep(0.05)
        assert rig.events.touches
    finally:
        standin.close()


def test_a_setup_that_fails_after_connecting_is_retried_with_backoff(rig):
    """A camera subscription or Autonomous Life call failing on every new connection: each try waits its
    backoff (it reconnected at once, tens of times a second, each time a new session)."""
    tries: list[float] = []

    def failing_setup() -> None:
        tries.append(time.monotonic())
        raise RuntimeError("ALVideoDevice: more than 6 subscribers")

    logs: list[str] = []
    link = NaoqiLink(rig.url, "nao", "", [], lambda *_: None, failing_setup, lambda _, message: logs.append(message),
                     Backoff(0.2, 1.0))
    link.start()
    time.sleep(1.5)
    link.close()
    assert 2 <= len(tries) <= 5, len(tries)  # 0, 0.2, 0.6, 1.4 s
    assert all(later - earlier >= 0.15 for earlier, later in zip(tries, tries[1:], strict=False)), tries
    assert any("setup after connecting failed: ALVideoDevice: more than 6 subscribers; retrying in" in m
               for m in logs), logs
    assert not link.ready.is_set()


def test_the_camera_ends_its_last_subscription_before_subscribing_again(rig):
    """After every reconnection to a robot that kept running, as many times as Wi-Fi drops."""
    from pepper_bridge.naoqi_camera import subscribe_top_camera

    video, handle, handles = rig.link.service("ALVideoDevice"), "", []
    for _ in range(10):  # more drops than the 6 subscriptions NAOqi allows a name
        handle = subscribe_top_camera(video, "socialdqn_camera", handle, 1, 0, 10)
        handles.append(handle)
        assert list(rig.standin.video.subscribers) == [handle]
    assert len(set(handles)) == 10
    rig.standin.video.subscribers.clear()  # NAOqi restarted: the old handle is unknown there
    assert subscribe_top_camera(video, "socialdqn_camera", handle, 1, 0, 10) not in handles


def test_a_failed_29_connection_never_shows_the_password():
    logs: list[str] = []
    link = NaoqiLink("tcps://127.0.0.1:9", "nao", "hunter2-secret", [], lambda *_: None, lambda: None,
                     lambda _, message: logs.append(message), Backoff(0.05, 0.1))
    link.start()
    deadline = time.monotonic() + 5
    while len(logs) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    link.close()
    assert len(logs) >= 3 and all("unreachable" in m for m in logs)
    assert not any("secret" in m for m in logs)


def test_the_video_stand_in_serves_each_subscriber_its_own_mode_and_never_reuses_a_handle(rig):
    """Over real qi: a pure red 640x480 picture reaches a kVGA kBGR subscriber as (0, 0, 255) at 640x480 and
    a kQVGA kYuv one as its grey, round(0.299 * 255) = 76, at 320x240; handles stay unique after an unsubscribe."""
    rig.standin.video.frame = np.zeros((480, 640, 3), np.uint8)
    rig.standin.video.frame[:, :, 0] = 255  # RGB red
    video = rig.link.service("ALVideoDevice")
    vga_bgr = video.subscribeCamera("test", 0, 2, 13, 10)
    qvga_grey = video.subscribeCamera("test", 0, 1, 0, 10)
    width, height, layers, space, *_, data = video.getImageRemote(vga_bgr)
    assert (width, height, layers, space) == (640, 480, 3, 13)
    pixels = np.frombuffer(bytes(data), np.uint8).reshape(480 * 640, 3)
    assert (pixels == [0, 0, 255]).all()  # blue, green, red
    width, height, layers, space, *_, data = video.getImageRemote(qvga_grey)
    assert (width, height, layers, space) == (320, 240, 1, 0)
    assert set(np.frombuffer(bytes(data), np.uint8).tolist()) == {76}
    video.unsubscribe(vga_bgr)
    again = video.subscribeCamera("test", 0, 1, 11, 10)
    assert len({vga_bgr, qvga_grey, again}) == 3
    with pytest.raises(RuntimeError, match="kQVGA, kVGA"):
        video.subscribeCamera("test", 0, 3, 11, 10)  # k4VGA is not served
