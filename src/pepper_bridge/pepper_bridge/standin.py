"""NAOqi stand-in services served by the real ``qi`` library on 127.0.0.1, for tests and desk rehearsal.

There is no robot here, so the NAOqi side is the only thing imitated: the services the bridge uses
(ALMotion, ALMemory, ALTextToSpeech, ALAnimationPlayer, ALTracker, ALBasicAwareness,
ALAutonomousLife, ALGazeAnalysis, ALFaceCharacteristics, ALVideoDevice) with NAOqi's method names, served over
real qi RPC, so the bridge connects to it exactly as to a Pepper. Every call is recorded (with
its arguments and the time it arrived) and blocking motions take their real duration unless killed;
``motion.delay_s`` makes motion commands take effect that much later, as a busy robot or a slow
link would, which is when a stop has to kill a command that arrived after its ``killAll``. Touch and
gaze events are raised with :meth:`NaoqiStandIn.raise_event`, or automatically for a rehearsal.

    naoqi_standin --port 9559 --touch-probability 0.7 --calls calls.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import qi
from socialdqn_common.camera import NAOQI_RESOLUTIONS

from pepper_bridge.body import JointLimits
from pepper_bridge.social_events import GAZE_STARTS, GAZE_STOPS, HAND_KEYS

BASE_MOTION = ("move", "moveTo", "moveToward")


class CallLog:
    def __init__(self, path: Path | None = None) -> None:
        self.calls: list[dict[str, Any]] = []
        self.lock = threading.Lock()
        self.file = open(path, "a") if path else None  # noqa: SIM115 - closed in close()
        self.listeners: list[Any] = []

    def add(self, service: str, method: str, *args: Any) -> None:
        entry = {"t": time.monotonic(), "service": service, "method": method, "args": [_plain(a) for a in args]}
        with self.lock:
            self.calls.append(entry)
            if self.file:
                self.file.write(json.dumps(entry) + "\n")
                self.file.flush()
        for listener in list(self.listeners):  # a listener may remove itself
            listener(entry)

    def of(self, service: str, method: str | None = None) -> list[dict[str, Any]]:
        with self.lock:
            return [c for c in self.calls if c["service"] == service and (method is None or c["method"] == method)]

    def close(self) -> None:
        if self.file:
            self.file.close()


def _plain(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value if isinstance(value, str | int | float | bool) or value is None else str(value)


@qi.multiThreaded()  # a kill or a stopAll must reach a service while its blocking call runs
class _Service:
    NAME = ""

    def __init__(self, log: CallLog) -> None:
        self.log = log

    def _record(self, method: str, *args: Any) -> None:
        self.log.add(self.NAME, method, *args)

    @qi.nobind
    def release_blocked(self) -> None:
        """End any call of this service that is blocked waiting (before the service is torn down)."""


class Motion(_Service):
    NAME = "ALMotion"

    def __init__(self, log: CallLog, limits: dict[str, tuple[float, float]]) -> None:
        super().__init__(log)
        self.limits = limits
        self.angles = {name: 0.0 for name in limits}
        self.killed = threading.Event()
        self.delay_s = 0.0  # how late motion commands take effect after they arrive
        self.lock = threading.Lock()
        self.running = 0  # interpolations moving the robot now
        self.collision_protection = {"Arms": True}
        self.awake = False

    @qi.bind(qi.Void, [qi.Dynamic, qi.Dynamic, qi.Dynamic, qi.Bool])
    def angleInterpolation(self, names, angles, times, is_absolute):  # noqa: N802 - NAOqi's names
        self._record("angleInterpolation", names, angles, times, is_absolute)
        time.sleep(self.delay_s)  # a kill that comes meanwhile finds nothing to kill yet
        self.killed.clear()
        duration = max((max(t) if isinstance(t, list) else t) for t in times) if times else 0.0
        with self.lock:
            self.running += 1
        try:
            if not self.killed.wait(float(duration)):
                for name, value in zip(names, angles, strict=False):
                    self.angles[name] = float(value[-1] if isinstance(value, list) else value)
        finally:
            with self.lock:
                self.running -= 1

    @qi.nobind
    def release_blocked(self) -> None:
        self.killed.set()

    @qi.nobind
    def moving(self) -> bool:
        """Whether an interpolation is moving the robot right now (for the tests, not served over qi)."""
        with self.lock:
            return self.running > 0

    @qi.bind(qi.Void, [qi.Dynamic, qi.Dynamic, qi.Float])
    def setAngles(self, names, angles, speed):  # noqa: N802
        self._record("setAngles", names, angles, speed)
        time.sleep(self.delay_s)
        for name, value in zip(names, angles, strict=False):
            self.angles[name] = float(value)

    @qi.bind(qi.List(qi.Float), [qi.Dynamic, qi.Bool])
    def getAngles(self, names, use_sensors):  # noqa: N802
        names = [names] if isinstance(names, str) else names
        return [self.angles.get(n, 0.0) for n in names]

    @qi.bind(qi.Dynamic, [qi.String])
    def getLimits(self, name):  # noqa: N802 - [[min, max, max velocity, max torque]]
        low, high = self.limits[name]
        return [[low, high, 7.0, 1.0]]

    @qi.bind(qi.Void, [qi.Dynamic])
    def killTasksUsingResources(self, names):  # noqa: N802
        self._record("killTasksUsingResources", names)
        self.killed.set()

    @qi.bind(qi.Void, [])
    def killAll(self):  # noqa: N802
        self._record("killAll")
        self.killed.set()

    @qi.bind(qi.Void, [])
    def stopMove(self):  # noqa: N802
        self._record("stopMove")

    @qi.bind(qi.Void, [qi.String, qi.Bool])
    def setExternalCollisionProtectionEnabled(self, part, enabled):  # noqa: N802
        self._record("setExternalCollisionProtectionEnabled", part, enabled)
        self.collision_protection[part] = bool(enabled)

    @qi.bind(qi.Bool, [qi.String])
    def getExternalCollisionProtectionEnabled(self, part):  # noqa: N802
        return self.collision_protection.get(part, True)

    @qi.bind(qi.Void, [])
    def wakeUp(self):  # noqa: N802
        self._record("wakeUp")
        self.awake = True

    @qi.bind(qi.Void, [])
    def rest(self):
        self._record("rest")
        self.awake = False

    @qi.bind(qi.Bool, [])
    def robotIsWakeUp(self):  # noqa: N802
        return self.awake

    # Base motion exists on the real ALMotion; the stand-in records it so tests can prove it never happens.
    @qi.bind(qi.Void, [qi.Float, qi.Float, qi.Float])
    def move(self, x, y, theta):
        self._record("move", x, y, theta)

    @qi.bind(qi.Void, [qi.Float, qi.Float, qi.Float])
    def moveTo(self, x, y, theta):  # noqa: N802
        self._record("moveTo", x, y, theta)

    @qi.bind(qi.Void, [qi.Float, qi.Float, qi.Float])
    def moveToward(self, x, y, theta):  # noqa: N802
        self._record("moveToward", x, y, theta)


class _Subscriber:
    def __init__(self) -> None:
        self.signal = qi.Signal("m")


class Memory(_Service):
    NAME = "ALMemory"

    def __init__(self, log: CallLog) -> None:
        super().__init__(log)
        self.subscribers: dict[str, list[_Subscriber]] = {}
        self.data: dict[str, Any] = {"PeoplePerception/PeopleList": []}
        self.lock = threading.Lock()

    @qi.bind(qi.Object, [qi.String])
    def subscriber(self, key):
        self._record("subscriber", key)
        subscriber = _Subscriber()
        with self.lock:
            self.subscribers.setdefault(key, []).append(subscriber)
        return subscriber

    @qi.bind(qi.Dynamic, [qi.String])
    def getData(self, key):  # noqa: N802
        if key not in self.data:
            raise RuntimeError(f"ALMemory: key {key} does not exist")
        return self.data[key]

    @qi.bind(qi.Void, [qi.String, qi.Dynamic])
    def raiseEvent(self, key, value):  # noqa: N802
        self.data[key] = value
        with self.lock:
            subscribers = list(self.subscribers.get(key, []))
        for subscriber in subscribers:
            subscriber.signal(value)


class TextToSpeech(_Service):
    NAME = "ALTextToSpeech"

    def __init__(self, log: CallLog) -> None:
        super().__init__(log)
        self.stopped = threading.Event()

    @qi.bind(qi.Void, [qi.String])
    def say(self, text):
        self._record("say", text)
        self.stopped.clear()
        self.stopped.wait(0.05 * len(text))

    @qi.bind(qi.Void, [])
    def stopAll(self):  # noqa: N802
        self._record("stopAll")
        self.stopped.set()

    @qi.nobind
    def release_blocked(self) -> None:
        self.stopped.set()


class AnimationPlayer(_Service):
    NAME = "ALAnimationPlayer"
    DURATION_S = 3.0

    def __init__(self, log: CallLog, motion: Motion) -> None:
        super().__init__(log)
        self.motion = motion

    @qi.bind(qi.Void, [qi.String])
    def run(self, name):
        self._record("run", name)
        self.motion.killed.clear()
        self.motion.killed.wait(self.DURATION_S)  # an animation is ALMotion's: killAll ends it


class Tracker(_Service):
    NAME = "ALTracker"

    @qi.bind(qi.Void, [qi.String, qi.Dynamic])
    def registerTarget(self, target, parameter):  # noqa: N802
        self._record("registerTarget", target, parameter)

    @qi.bind(qi.Void, [qi.String])
    def track(self, target):
        self._record("track", target)

    @qi.bind(qi.Void, [])
    def stopTracker(self):  # noqa: N802
        self._record("stopTracker")

    @qi.bind(qi.Void, [])
    def unregisterAllTargets(self):  # noqa: N802
        self._record("unregisterAllTargets")


class BasicAwareness(_Service):
    NAME = "ALBasicAwareness"

    @qi.bind(qi.Void, [qi.Bool])
    def setEnabled(self, enabled):  # noqa: N802
        self._record("setEnabled", enabled)

    @qi.bind(qi.Void, [qi.String])
    def setEngagementMode(self, mode):  # noqa: N802
        self._record("setEngagementMode", mode)

    @qi.bind(qi.Void, [qi.String])
    def setTrackingMode(self, mode):  # noqa: N802
        self._record("setTrackingMode", mode)

    @qi.bind(qi.Void, [qi.String, qi.Bool])
    def setStimulusDetectionEnabled(self, stimulus, enabled):  # noqa: N802
        self._record("setStimulusDetectionEnabled", stimulus, enabled)


class AutonomousLife(_Service):
    NAME = "ALAutonomousLife"

    def __init__(self, log: CallLog) -> None:
        super().__init__(log)
        self.state = "solitary"

    @qi.bind(qi.String, [])
    def getState(self):  # noqa: N802
        return self.state

    @qi.bind(qi.Void, [qi.String])
    def setState(self, state):  # noqa: N802
        self._record("setState", state)
        self.state = state


class GazeAnalysis(_Service):
    NAME = "ALGazeAnalysis"

    @qi.bind(qi.Void, [qi.Float])
    def setTolerance(self, tolerance):  # noqa: N802
        self._record("setTolerance", tolerance)


class FaceCharacteristics(_Service):
    NAME = "ALFaceCharacteristics"

    def __init__(self, log: CallLog, memory: Memory) -> None:
        super().__init__(log)
        self.memory = memory
        self.expression = [0.1, 0.8, 0.05, 0.03, 0.02]  # neutral, happy, surprised, angry, sad

    @qi.bind(qi.Bool, [qi.Int32])
    def analyzeFaceCharacteristics(self, person_id):  # noqa: N802
        self._record("analyzeFaceCharacteristics", person_id)
        self.memory.data[f"PeoplePerception/Person/{person_id}/ExpressionProperties"] = list(self.expression)
        return True


class _Signature:
    """A qi type signature qi's own helpers cannot spell (``qi.Struct`` is broken in 3.1.5)."""

    def __init__(self, signature: str) -> None:
        self.signature = signature

    def __str__(self) -> str:
        return self.signature


IMAGE_SIGNATURE = _Signature("(iiiiiir)")  # width, height, layers, colour space, seconds, microseconds, data


class VideoDevice(_Service):
    NAME = "ALVideoDevice"
    MAX_SUBSCRIBERS = 6  # per name, as on the robot
    SIZES = {mode_id: (width, height) for mode_id, width, height in NAOQI_RESOLUTIONS.values()}  # kQVGA, kVGA
    COLOR_SPACES = (0, 11, 13)  # kYuv (its Y plane: grey), kRGB, kBGR

    def __init__(self, log: CallLog) -> None:
        super().__init__(log)
        _, width, height = NAOQI_RESOLUTIONS["vga"]
        self.frame = np.full((height, width, 3), 128, np.uint8)  # RGB of any size; set it to show something else
        self.subscribers: dict[str, tuple[int, int]] = {}  # handle: its resolution id and colour space
        self._numbers = itertools.count()  # a handle is never reused, even after an unsubscribe
        self._subscribing = threading.Lock()  # qi calls arrive on its worker threads

    @qi.bind(qi.String, [qi.String, qi.Int32, qi.Int32, qi.Int32, qi.Int32])
    def subscribeCamera(self, name, camera, resolution, color_space, fps):  # noqa: N802
        self._record("subscribeCamera", name, camera, resolution, color_space, fps)
        if resolution not in self.SIZES or color_space not in self.COLOR_SPACES:
            raise RuntimeError(f"the stand-in serves resolutions {tuple(self.SIZES)} (kQVGA, kVGA) in colour spaces "
                               f"{self.COLOR_SPACES} (kYuv, kRGB, kBGR) only")
        with self._subscribing:
            if len(self.subscribers) >= self.MAX_SUBSCRIBERS:
                raise RuntimeError(f"ALVideoDevice: more than {self.MAX_SUBSCRIBERS} subscribers")
            handle = f"{name}_{next(self._numbers)}"
            self.subscribers[handle] = (resolution, color_space)
        return handle

    @qi.bind(IMAGE_SIGNATURE, [qi.String])
    def getImageRemote(self, handle):  # noqa: N802
        """``frame`` at the handle's resolution (averaged down or stretched when its size differs)."""
        if handle not in self.subscribers:
            raise RuntimeError(f"ALVideoDevice: unknown subscriber {handle}")
        resolution, color_space = self.subscribers[handle]
        frame, size = self.frame, self.SIZES[resolution]
        if frame.shape[1::-1] != size:
            shrink = frame.shape[1] > size[0]
            frame = cv2.resize(frame, size, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
        if color_space == 0:
            frame = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)[:, :, None]
        elif color_space == 13:
            frame = frame[:, :, ::-1]
        now = time.time()
        return [frame.shape[1], frame.shape[0], frame.shape[2], color_space, int(now),
                int((now % 1) * 1e6), np.ascontiguousarray(frame).tobytes()]

    @qi.bind(qi.Bool, [qi.String])
    def unsubscribe(self, handle):
        self._record("unsubscribe", handle)
        self.subscribers.pop(handle, None)
        return True


def is_offer(call: dict[str, Any]) -> bool:
    """The handshake's first motion: hand and shoulder together (choreography's ``handshake.offer``)."""
    return call["method"] == "angleInterpolation" and {"RHand", "RShoulderPitch"} <= set(call["args"][0])


class NaoqiStandIn:
    """The stand-in services on one standalone qi session (its own service directory)."""

    def __init__(self, version: str = "2.5", log: CallLog | None = None,
                 limits: dict[str, tuple[float, float]] | None = None) -> None:
        self.version = version
        self.log = log or CallLog()
        self.limits = dict(limits or JointLimits.shipped().limits)
        self.session: Any = None
        self.url = ""

    def serve(self, url: str = "tcp://127.0.0.1:0") -> str:
        if not url.startswith("tcp://127.0.0.1:"):
            raise ValueError("the stand-in serves on loopback only: tcp://127.0.0.1:<port>")
        qi.logging.setLevel(qi.logging.ERROR)
        self.session = qi.Session()
        self.session.listenStandalone(url)
        self.url = next(e for e in self.session.endpoints() if e.startswith("tcp://127.0.0.1"))
        self.motion = Motion(self.log, self.limits)
        self.memory = Memory(self.log)
        self.video = VideoDevice(self.log)
        self.services: list[_Service] = [
            self.motion, self.memory, TextToSpeech(self.log), AnimationPlayer(self.log, self.motion),
            BasicAwareness(self.log), AutonomousLife(self.log), GazeAnalysis(self.log),
            FaceCharacteristics(self.log, self.memory), self.video,
        ]
        if self.version == "2.5":  # ALTracker is gone on NAOqi 2.9
            self.services.append(Tracker(self.log))
        self.service_ids = [self.session.registerService(service.NAME, service) for service in self.services]
        return self.url

    def raise_event(self, key: str, value: Any) -> None:
        self.memory.raiseEvent(key, value)

    def touch_after_offer(self, delay_s: float, key: str = HAND_KEYS[0], release_after_s: float | None = 1.0) -> None:
        """Touch the hand ``delay_s`` after the next handshake offer motion starts (it takes 2 s), timed
        from the robot's side so the caller's own scheduling delays cannot move it, and let go
        ``release_after_s`` later (None: held until the caller raises the release)."""
        def on_call(call: dict[str, Any]) -> None:
            if is_offer(call):
                self.log.listeners.remove(on_call)
                _later(delay_s, self.raise_event, key, 1.0)
                if release_after_s is not None:
                    _later(delay_s + release_after_s, self.raise_event, key, 0.0)
        self.log.listeners.append(on_call)

    def close(self) -> None:
        if self.session is not None:
            # a call still blocked in a service (an interpolation the bridge sent as it exited) must end
            # before its service is unregistered under it
            for service in self.services:
                service.release_blocked()
            deadline = time.monotonic() + 5.0
            while self.motion.moving() and time.monotonic() < deadline:
                time.sleep(0.01)
            for service_id in reversed(self.service_ids):  # closing with services registered aborts at exit
                self.session.unregisterService(service_id)
            self.session.close()
            self.session = None


class Rehearsal:
    """Plays a cooperative person: touches the offered hand and looks at a waving robot, at random."""

    def __init__(self, standin: NaoqiStandIn, touch_probability: float, gaze_probability: float,
                 delay_s: float, seed: int) -> None:
        self.standin = standin
        self.touch_probability = touch_probability
        self.gaze_probability = gaze_probability
        self.delay_s = delay_s
        self.rng = random.Random(seed)
        standin.log.listeners.append(self.on_call)

    def on_call(self, call: dict[str, Any]) -> None:
        if call["method"] != "angleInterpolation":
            return
        if is_offer(call) and self.rng.random() < self.touch_probability:
            self._later(self.delay_s + 2.0, HAND_KEYS[0], 1.0)  # 2 s: the offer motion's duration
            self._later(self.delay_s + 3.0, HAND_KEYS[0], 0.0)  # and let go after a second
        if "LElbowRoll" in call["args"][0]:
            looks = self.rng.random() < self.gaze_probability
            self._later(0.5, GAZE_STARTS if looks else GAZE_STOPS, 1)

    def _later(self, delay: float, key: str, value: Any) -> None:
        _later(delay, self.standin.raise_event, key, value)


def _later(delay_s: float, raise_event: Callable[[str, Any], None], key: str, value: Any) -> None:
    """An ALMemory event ``delay_s`` from now, on a timer thread (as a person's touch comes)."""
    timer = threading.Timer(delay_s, raise_event, (key, value))
    timer.daemon = True
    timer.start()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=9559, help="loopback port (NAOqi 2.5's is 9559)")
    parser.add_argument("--version", choices=("2.5", "2.9"), default="2.5", help="2.9 serves no ALTracker")
    parser.add_argument("--calls", type=Path, help="append every call as a JSON line to this file")
    parser.add_argument("--touch-probability", type=float, default=0.5, help="chance a handshake offer is taken")
    parser.add_argument("--gaze-probability", type=float, default=0.5, help="chance a wave is looked at")
    parser.add_argument("--touch-delay", type=float, default=1.0, help="seconds into the offer window")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--camera-image", type=Path, help="what ALVideoDevice shows (any image OpenCV reads)")
    args = parser.parse_args(argv)
    standin = NaoqiStandIn(args.version, CallLog(args.calls))
    url = standin.serve(f"tcp://127.0.0.1:{args.port}")
    if args.camera_image:
        image = cv2.imread(str(args.camera_image), cv2.IMREAD_COLOR)
        if image is None:
            parser.error(f"cannot read {args.camera_image}")
        _, width, height = NAOQI_RESOLUTIONS["vga"]  # the largest mode served: resized once, not per image
        standin.video.frame = cv2.cvtColor(cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA),
                                           cv2.COLOR_BGR2RGB)
    Rehearsal(standin, args.touch_probability, args.gaze_probability, args.touch_delay, args.seed)
    print(f"NAOqi {args.version} stand-in serving on {url} (Ctrl-C to stop)", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    standin.close()
    standin.log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
