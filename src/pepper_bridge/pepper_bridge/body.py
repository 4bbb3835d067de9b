"""Pepper's body as the bridge is allowed to move it: the one place NAOqi motion calls are made.

Every joint target is clamped to Pepper's limits (the shipped table, narrowed by what the robot's
``ALMotion.getLimits`` reports), speeds are capped, and there is deliberately no base motion: this
class has no ``move``/``moveTo`` and nothing in the bridge publishes ``/cmd_vel``. Blocking calls run
as qi futures so an emergency stop or a reset can cut them short (:class:`Cancelled`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from functools import cache
from importlib import resources
from typing import Any

import yaml

Keyframes = Mapping[str, tuple[list[float], list[float]]]  # joint -> (times s, angles rad)
HEAD = ("HeadYaw", "HeadPitch")


class Cancelled(Exception):
    """The running action was cut short (emergency stop, reset, shutdown)."""


@cache
def choreography() -> dict[str, Any]:
    """The shipped joint limits, poses and action keyframes (``pepper_bridge/data/pepper.yaml``)."""
    return yaml.safe_load(resources.files("pepper_bridge").joinpath("data/pepper.yaml").read_text())


class JointLimits:
    def __init__(self, limits: Mapping[str, tuple[float, float]]) -> None:
        self.limits = {name: (float(low), float(high)) for name, (low, high) in limits.items()}

    @classmethod
    def shipped(cls) -> JointLimits:
        return cls(choreography()["joint_limits"])

    def narrowed(self, name: str, low: float, high: float) -> None:
        """Intersect with the robot's own limits for ``name`` (they are authoritative)."""
        own_low, own_high = self.limits[name]
        new_low, new_high = max(own_low, float(low)), min(own_high, float(high))
        if new_low <= new_high:
            self.limits[name] = (new_low, new_high)

    def clamp(self, name: str, value: float) -> float:
        if name not in self.limits:
            raise ValueError(f"joint {name!r} is not one the bridge may move ({', '.join(self.limits)})")
        low, high = self.limits[name]
        return min(max(float(value), low), high)


class NaoqiBody:
    """Motion, speech and tracking calls on the services of one connected qi session."""

    def __init__(self, service: Callable[[str], Any], limits: JointLimits, cancel: threading.Event,
                 max_speed: float = 0.3, warn: Callable[[str], None] = lambda _: None) -> None:
        self.service = service
        self.limits = limits
        self.cancel = cancel
        self.max_speed = max_speed
        self.warn = warn

    def _clamped(self, name: str, value: float) -> float:
        clamped = self.limits.clamp(name, value)
        if abs(clamped - value) > 1e-6:
            self.warn(f"{name} target {value:.4f} rad clamped to {clamped:.4f} (joint limit)")
        return clamped

    def _wait(self, future: Any, on_cancel: Callable[[], None]) -> Any:
        while not future.isFinished():
            if self.cancel.is_set():
                on_cancel()
                raise Cancelled()
            future.wait(50)
        return future.value()  # raises the remote error, if any

    def check(self) -> None:
        if self.cancel.is_set():
            raise Cancelled()

    def pause(self, seconds: float) -> None:
        if self.cancel.wait(seconds):
            raise Cancelled()

    def interpolate(self, keyframes: Keyframes) -> None:
        """``ALMotion.angleInterpolation`` (absolute, blocking) over the given keyframes."""
        self.check()
        names = list(keyframes)
        angles = [[self._clamped(name, a) for a in keyframes[name][1]] for name in names]
        times = [[float(t) for t in keyframes[name][0]] for name in names]
        motion = self.service("ALMotion")
        future = motion.angleInterpolation(names, angles, times, True, _async=True)
        self._wait(future, lambda: motion.killTasksUsingResources(names))

    def set_angles(self, pose: Mapping[str, float], speed: float) -> None:
        """``ALMotion.setAngles`` (non-blocking) at a speed fraction capped by ``max_speed``."""
        self.check()
        names = list(pose)
        self.service("ALMotion").setAngles(names, [self._clamped(n, pose[n]) for n in names],
                                           min(float(speed), self.max_speed))

    def head_angles(self) -> tuple[float, float]:
        yaw, pitch = self.service("ALMotion").getAngles(list(HEAD), True)
        return float(yaw), float(pitch)

    def say(self, text: str) -> None:
        if text:
            tts = self.service("ALTextToSpeech")
            self._wait(tts.say(text, _async=True), tts.stopAll)

    def animate(self, name: str) -> None:
        player = self.service("ALAnimationPlayer")
        future = player.run(name, _async=True)
        self._wait(future, future.cancel)

    def start_face_tracking(self, face_size: float) -> None:
        awareness = self.service("ALBasicAwareness")
        awareness.setEngagementMode("FullyEngaged")
        awareness.setTrackingMode("Head")
        for stimulus in ("People", "Movement", "Sound", "Touch"):
            awareness.setStimulusDetectionEnabled(stimulus, True)
        awareness.setEnabled(True)
        tracker = self.service("ALTracker")
        tracker.registerTarget("Face", float(face_size))
        tracker.track("Face")

    def stop_face_tracking(self) -> None:
        tracker = self.service("ALTracker")
        tracker.stopTracker()
        tracker.unregisterAllTargets()
        self.service("ALBasicAwareness").setEnabled(False)

    def stop_all_motion(self) -> None:
        """Emergency stop: end every motion task now (never touches the base's stiffness)."""
        motion = self.service("ALMotion")
        motion.killAll()
        motion.stopMove()
