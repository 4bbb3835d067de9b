"""The four social actions on Pepper, with the reference's calls and timings (``data/pepper.yaml``).

Each action returns the events of its window: a hand touch inside the handshake's offer window,
and whether someone looked at the robot while it waved. The reward is computed downstream from
these, exactly as in simulation.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pepper_bridge.body import HEAD, NaoqiBody, choreography
from pepper_bridge.social_events import SocialEvents

MAX_OFFER_WINDOW_S = 10.0  # the offer is time-boxed (docs/pepper.md §6: 5 s is the reference)


@dataclass(frozen=True)
class Options:
    """Frozen: a change (ALTracker missing after a reconnection) is a new object handed to the worker whole."""

    look_mode: str = "tracker"  # tracker (ALTracker, NAOqi 2.5) | head_pointing (NAOqi 2.9, from perception)
    wave_style: str = "keyframes"  # keyframes (the reference's arm motion) | animation (stock Hey_1)
    greeting: str = "Hello"  # said while waving; "" = silent
    offer_window_s: float = 5.0
    camera_hfov_deg: float = 56.3
    camera_vfov_deg: float = 43.7

    def __post_init__(self) -> None:
        if self.look_mode not in ("tracker", "head_pointing"):
            raise ValueError(f"look_mode must be tracker or head_pointing, not {self.look_mode!r}")
        if self.wave_style not in ("keyframes", "animation"):
            raise ValueError(f"wave_style must be keyframes or animation, not {self.wave_style!r}")
        if not 0.5 <= self.offer_window_s <= MAX_OFFER_WINDOW_S:
            raise ValueError(f"offer_window_s must be within 0.5..{MAX_OFFER_WINDOW_S:g} s, not {self.offer_window_s}")


@dataclass
class Outcome:
    hand_touch: bool = False
    eye_gaze: bool = False
    detail: str = ""


def _keyframes(spec: dict[str, Any]) -> dict[str, tuple[list[float], list[float]]]:
    return {joint: (times, angles) for joint, (times, angles) in spec.items()}


REST_SPEED = 0.2


def rest_targets() -> dict[str, float]:
    """Head neutral and both arms at their rest pose (not ``ALMotion.rest``, which crouches)."""
    poses = choreography()["poses"]
    return {**poses["head_neutral"], **poses["left_arm_rest"], **poses["right_arm_rest"]}


def rest_pose(body: NaoqiBody, speed: float = REST_SPEED) -> None:
    body.set_angles(rest_targets(), speed)


def face_bearing(roi: list[int], width: int, height: int, hfov_deg: float, vfov_deg: float) -> tuple[float, float]:
    """Yaw and pitch offsets (rad) from the camera axis to the centre of a face box (yaw + = left, pitch + = down)."""
    x, y, w, h = roi
    dx = (x + w / 2) / width - 0.5
    dy = (y + h / 2) / height - 0.5
    return -dx * math.radians(hfov_deg), dy * math.radians(vfov_deg)


def _head_at(samples: list[tuple[float, float, float]], moment: float) -> tuple[float, float]:
    """The head's (yaw, pitch) at ``moment``: the last sample taken by then (the first, for a frame taken
    before the look began)."""
    taken = [sample for sample in samples if sample[0] <= moment]
    _, yaw, pitch = taken[-1] if taken else samples[0]
    return yaw, pitch


class Choreographer:
    def __init__(self, body: NaoqiBody, events: SocialEvents, options: Options,
                 latest_face: Callable[[], tuple[list[int], int, int, float] | None] = lambda: None,
                 rng: random.Random | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.body = body
        self.events = events
        self.options = options
        # (roi, width, height, when its frame was taken, on ``clock``) of a fresh face from perception, or None
        self.latest_face = latest_face
        self.rng = rng or random.Random()
        self.clock = clock
        self.spec = choreography()

    def run(self, action: str) -> Outcome:
        return {"wait": self.wait, "look": self.look, "wave": self.wave, "handshake": self.handshake,
                "reset": self.reset}[action]()

    def wait(self) -> Outcome:
        spec = self.spec["wait"]
        target = self.rng.choice(spec["targets"])
        if target is None:
            self.body.pause(spec["move_s"])
            detail = "no head motion"
        else:
            self.body.interpolate({joint: ([spec["move_s"]], [target[joint]]) for joint in HEAD})
            detail = f"head to yaw {target['HeadYaw']:+.2f} pitch {target['HeadPitch']:+.2f}"
        self.body.set_angles(self.spec["poses"]["head_neutral"], spec["neutral_speed"])
        self.body.pause(spec["pause_s"])
        return Outcome(detail=detail)

    def look(self) -> Outcome:
        spec = self.spec["look"]
        if self.options.look_mode == "tracker":
            try:  # a stop or reset can cut the start itself short, after awareness is on
                self.body.start_face_tracking(spec["face_size"])
                self.body.pause(spec["duration_s"])
            finally:
                self.body.stop_face_tracking()
            return Outcome(detail="ALTracker face tracking")
        end = self.clock() + spec["duration_s"]
        pointed, used = 0, None
        gain = spec["pointing_gain"]
        head: list[tuple[float, float, float]] = []  # (time, yaw, pitch) of each turn of the loop
        while self.clock() < end:
            yaw, pitch = self.body.head_angles()
            head.append((self.clock(), yaw, pitch))
            face = self.latest_face()
            if face is not None and face[3] != used:  # each box once: applied again, its offset would add up
                used = face[3]
                # the face's bearing is the box's offset from where the head was when the frame was taken:
                # from where it is now, a frame or two later, the head would overshoot
                then_yaw, then_pitch = _head_at(head, face[3])
                yaw_off, pitch_off = face_bearing(*face[:3], self.options.camera_hfov_deg, self.options.camera_vfov_deg)
                self.body.set_angles({"HeadYaw": yaw + gain * (then_yaw + yaw_off - yaw),
                                      "HeadPitch": pitch + gain * (then_pitch + pitch_off - pitch)},
                                     spec["pointing_speed"])
                pointed += 1
            self.body.pause(spec["pointing_period_s"])
        return Outcome(detail=f"head pointing, {pointed} corrections")

    def wave(self) -> Outcome:
        spec = self.spec["wave"]
        start = self.clock()
        if self.options.wave_style == "animation":
            self.body.animate(spec["animation"])
        else:
            self.body.interpolate(_keyframes(spec["keyframes"]))
        self.body.say(self.options.greeting)
        self.body.set_angles(self.spec["poses"]["left_arm_rest"], spec["rest_speed"])
        gaze = self.events.gazed_between(start, self.clock())
        return Outcome(eye_gaze=gaze, detail="looked at" if gaze else "not looked at")

    def handshake(self) -> Outcome:
        spec = self.spec["handshake"]
        try:
            self.body.interpolate(_keyframes(spec["offer"]))  # hand opens while the arm comes forward
            window_start = self.clock()
            touched = self.events.wait_touch(window_start, window_start + self.options.offer_window_s,
                                             self.body.cancel.is_set)
            waited = self.clock() - window_start  # to the touch, not to the end of the shake
            self.body.check()
            if touched:
                self.body.set_angles(spec["grip"], spec["grip_speed"])
                self.body.interpolate(_keyframes(spec["shake"]))
        finally:  # retract slowly whatever happened, unless an emergency stop owns the arm now
            if not self.body.cancel.is_set():
                self.body.set_angles(self.spec["poses"]["right_arm_rest"], spec["rest_speed"])
        return Outcome(hand_touch=touched, detail=f"touched after {waited:.2f} s" if touched else
                       f"no touch in {self.options.offer_window_s:g} s")

    def reset(self) -> Outcome:
        rest_pose(self.body)
        return Outcome(detail="rest pose")
