"""Pepper's body as the bridge is allowed to move it: the one place NAOqi motion calls are made.

Every joint target is clamped to Pepper's limits (the shipped table, narrowed by what the robot's
``ALMotion.getLimits`` reports), speeds are capped, and there is deliberately no base motion: this
class has no ``move``/``moveTo`` and nothing in the bridge publishes ``/cmd_vel``. Blocking calls run
as qi futures so an emergency stop or a reset can cut them short (:class:`Cancelled`).

Every call that makes the robot move or speak is sent through one :class:`MotionGate`, which the
emergency stop closes: a stop that has returned means nothing more reaches NAOqi until the resume.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from functools import cache
from importlib import resources
from types import MappingProxyType
from typing import Any

import yaml

Keyframes = Mapping[str, tuple[list[float], list[float]]]  # joint -> (times s, angles rad)
HEAD = ("HeadYaw", "HeadPitch")


class Cancelled(Exception):
    """The running action was cut short (emergency stop, reset, shutdown)."""


class Stopped(Cancelled):
    """The motion gate is closed (emergency stop, shutdown), or the call is of work queued before it closed."""


class MotionGate:
    """The one door every motion call passes, so that an emergency stop which has returned is final.

    A call is sent, as a qi future, under one lock and only while the gate is open and the caller's
    epoch is the current one. :meth:`close` takes the same lock, so once it has returned nothing more
    can be sent; it hands back the calls already sent that NAOqi has not answered, for the stop to
    kill what they start (:func:`halt`). :meth:`open` begins a new epoch, so work queued before the
    stop (a job taken off the queue as the stop landed) can never move the robot after the resume.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._open = True
        self.epoch = 0
        self._unanswered: list[Any] = []

    @property
    def is_open(self) -> bool:
        with self._lock:
            return self._open

    def send(self, epoch: int | None, method: Callable[..., Any], *args: Any) -> Any:
        """``method(*args)`` as a qi future, for work of ``epoch`` (None: whatever epoch is current);
        :class:`Stopped` when the gate is closed or that epoch has passed."""
        with self._lock:
            if not self._open or epoch not in (None, self.epoch):
                raise Stopped("emergency stop active" if not self._open else "queued before an emergency stop")
            future = method(*args, _async=True)
            self._unanswered = [f for f in self._unanswered if not f.isFinished()] + [future]
            return future

    def close(self) -> list[Any]:
        """Refuse every later call; returns the futures of calls sent before that are still unanswered."""
        with self._lock:
            self._open = False
            unanswered, self._unanswered = [f for f in self._unanswered if not f.isFinished()], []
            return unanswered

    def open(self) -> None:
        """Accept calls again, of work queued from now on only."""
        with self._lock:
            if not self._open:
                self._open, self.epoch = True, self.epoch + 1


def halt(motion: Any, unanswered: list[Any], timeout_s: float = 2.0) -> list[Any]:
    """``ALMotion.killAll`` until no call sent before the gate closed can still start a motion.

    NAOqi runs calls concurrently, so one sent before the stop may be executed after a ``killAll``;
    the kill is therefore repeated until every such call had been answered (so executed) before the
    latest ``killAll`` was sent. Returns the calls still unanswered after ``timeout_s``, whose motion
    the bridge could not stop.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        pending = [future for future in unanswered if not future.isFinished()]
        motion.killAll()
        if not pending or time.monotonic() >= deadline:
            return pending
        pending[0].wait(100)
        unanswered = pending


@cache
def choreography() -> dict[str, Any]:
    """The shipped joint limits, poses and action keyframes (``pepper_bridge/data/pepper.yaml``)."""
    return yaml.safe_load(resources.files("pepper_bridge").joinpath("data/pepper.yaml").read_text())


class JointLimits:
    """A joint-limit table that is never changed once built: a reconnection's narrowed table is a new
    object handed to the action worker whole, so no action ever clamps against a half-updated one."""

    def __init__(self, limits: Mapping[str, tuple[float, float]]) -> None:
        self.limits = MappingProxyType({name: (float(low), float(high)) for name, (low, high) in limits.items()})

    @classmethod
    def shipped(cls) -> JointLimits:
        return cls(choreography()["joint_limits"])

    def narrowed(self, robot: Mapping[str, tuple[float, float]]) -> JointLimits:
        """The intersection with the robot's own limits (they are authoritative), as a new table."""
        limits = dict(self.limits)
        for name, (low, high) in robot.items():
            own_low, own_high = limits[name]
            new_low, new_high = max(own_low, float(low)), min(own_high, float(high))
            if new_low <= new_high:
                limits[name] = (new_low, new_high)
        return JointLimits(limits)

    def clamp(self, name: str, value: float) -> float:
        if name not in self.limits:
            raise ValueError(f"joint {name!r} is not one the bridge may move ({', '.join(self.limits)})")
        low, high = self.limits[name]
        return min(max(float(value), low), high)


class NaoqiBody:
    """Motion, speech and tracking calls of one job (its ``epoch`` of the gate) on a connected qi session."""

    def __init__(self, service: Callable[[str], Any], limits: JointLimits, gate: MotionGate, epoch: int,
                 cancel: threading.Event, max_speed: float = 0.3, warn: Callable[[str], None] = lambda _: None) -> None:
        self.service = service
        self.limits = limits
        self.gate = gate
        self.epoch = epoch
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

    def _send(self, method: Callable[..., Any], *args: Any) -> Any:
        """A motion call through the gate, as a future: the cancel check is a shortcut, the gate decides."""
        self.check()
        return self.gate.send(self.epoch, method, *args)

    def _call(self, method: Callable[..., Any], *args: Any) -> Any:
        """A short motion call through the gate, waited for (raises the remote error, if any)."""
        return self._send(method, *args).value()

    def pause(self, seconds: float) -> None:
        if self.cancel.wait(seconds):
            raise Cancelled()

    def interpolate(self, keyframes: Keyframes) -> None:
        """``ALMotion.angleInterpolation`` (absolute, blocking) over the given keyframes."""
        names = list(keyframes)
        angles = [[self._clamped(name, a) for a in keyframes[name][1]] for name in names]
        times = [[float(t) for t in keyframes[name][0]] for name in names]
        motion = self.service("ALMotion")
        future = self._send(motion.angleInterpolation, names, angles, times, True)
        self._wait(future, lambda: motion.killTasksUsingResources(names))

    def set_angles(self, pose: Mapping[str, float], speed: float) -> None:
        """``ALMotion.setAngles`` (non-blocking) at a speed fraction capped by ``max_speed``."""
        names = list(pose)
        angles = [self._clamped(n, pose[n]) for n in names]
        self._call(self.service("ALMotion").setAngles, names, angles, min(float(speed), self.max_speed))

    def head_angles(self) -> tuple[float, float]:
        yaw, pitch = self.service("ALMotion").getAngles(list(HEAD), True)
        return float(yaw), float(pitch)

    def say(self, text: str) -> None:
        if text:
            tts = self.service("ALTextToSpeech")
            self._wait(self._send(tts.say, text), tts.stopAll)

    def animate(self, name: str) -> None:
        player = self.service("ALAnimationPlayer")
        future = self._send(player.run, name)
        self._wait(future, future.cancel)

    def start_face_tracking(self, face_size: float) -> None:
        """ALBasicAwareness and ALTracker move the head on their own, so they are started through the gate."""
        awareness = self.service("ALBasicAwareness")
        self._call(awareness.setEngagementMode, "FullyEngaged")
        self._call(awareness.setTrackingMode, "Head")
        for stimulus in ("People", "Movement", "Sound", "Touch"):
            self._call(awareness.setStimulusDetectionEnabled, stimulus, True)
        self._call(awareness.setEnabled, True)
        tracker = self.service("ALTracker")
        self._call(tracker.registerTarget, "Face", float(face_size))
        self._call(tracker.track, "Face")

    def stop_face_tracking(self) -> None:
        """Stopping calls pass a closed gate: they end motion, never start it."""
        stop_face_tracking(self.service)


def stop_face_tracking(service: Callable[[str], Any]) -> None:
    """End ALTracker's and ALBasicAwareness' own head motion (the action's end, and the emergency stop)."""
    tracker = service("ALTracker")
    tracker.stopTracker()
    tracker.unregisterAllTargets()
    service("ALBasicAwareness").setEnabled(False)
