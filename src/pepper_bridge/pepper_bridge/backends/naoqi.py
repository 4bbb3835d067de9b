"""The ``naoqi`` backend: the four actions on a real Pepper through ``qi``, one at a time.

Actions block for seconds, so they run on one worker thread; qi delivers touch and gaze events on
its own threads. Both hand their results to the rclpy executor through a guard condition, so the
bridge's bookkeeping and every publisher stay on the executor thread. The agent and the recorder
see the same topics as with the ``sim`` backend.

What the threads share is handed over explicitly: the link thread publishes each connection's
:class:`Setup` as one new object that a job reads once; a job's touch topic is a
:class:`TouchReport`; every motion call passes the :class:`MotionGate` that the emergency stop closes.
"""

from __future__ import annotations

import queue
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

from hri_msgs.msg import Gaze
from rclpy.node import Node
from rclpy.qos import QoSProfile
from socialdqn_common import topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import ActionStatus as Status
from socialdqn_common.records import FrameSignals, NaoqiExpression, RecordError, RobotCommand
from socialdqn_common.runtime import StartupError, declare, leveled_log, steady_timer
from socialdqn_msgs import msg as wire
from std_msgs.msg import Bool

from pepper_bridge.body import Cancelled, JointLimits, MotionGate, NaoqiBody, Stopped, halt, stop_face_tracking
from pepper_bridge.choreography import REST_SPEED, Choreographer, Options, rest_pose, rest_targets
from pepper_bridge.core import StopResult
from pepper_bridge.naoqi_link import NaoqiLink, NotConnected
from pepper_bridge.naoqi_params import declare_connection
from pepper_bridge.social_events import (
    GAZE_STARTS,
    GAZE_STOPS,
    HAND_KEYS,
    PERSON_LEFT,
    TOUCH_CHANGED,
    SocialEvents,
    TouchReport,
    right_hand_changes,
)

FACE_FRESH_S = 0.5
AUTONOMOUS_LIFE_STATES = ("", "disabled", "solitary", "interactive", "safeguard")  # "": leave it as it is
LOOKING_REPUBLISH_S = 0.25  # well under perception's naoqi_max_age_s (1 s)
HALT_TIMEOUT_S = 2.0  # how long the emergency stop waits for NAOqi to answer the motion calls sent before it


class FaceBox(NamedTuple):
    """Perception's latest face box, with when its frame was taken and when it arrived (monotonic s)."""

    roi: list[int]
    width: int
    height: int
    taken: float
    arrival: float


@dataclass
class Job:
    command: RobotCommand | None  # None: the watchdog's rest, reported to nobody
    epoch: int  # the motion gate's when queued: a job queued before an emergency stop never moves the robot
    touch: TouchReport | None = None  # the action's /pepper/hand_touch (None for the watchdog's rest)
    cancel: threading.Event = field(default_factory=threading.Event)


@dataclass(frozen=True)
class Setup:
    """What one connection found out about the robot (its joint limits, whether ALTracker is served),
    built whole on the link thread and handed over as one reference that each job reads once."""

    limits: JointLimits
    options: Options


class NaoqiBackend:
    name = "naoqi"

    def __init__(self, node: Node, report: Callable[[Status], None]) -> None:
        self.node = node
        self.report = report
        self.log = node.get_logger()
        p = self._params(node)
        self.events = SocialEvents()
        self.gate = MotionGate()
        self.setup = Setup(JointLimits.shipped(), self.options)
        self.wake_pending = threading.Event()  # wakeUp was refused by an emergency stop: the next job does it
        self.rng = random.Random(None if p["seed"] < 0 else p["seed"])
        self.max_speed = p["max_speed"]
        self.jobs: queue.Queue[Job | None] = queue.Queue()
        self.current: Job | None = None
        self.at_rest = False
        self.last_command = time.monotonic()
        self.last_handshake_end = -1e9
        self.latest_face: FaceBox | None = None
        self.inbox: queue.Queue[Callable[[], None]] = queue.Queue()
        self.wake = node.create_guard_condition(self._drain_inbox)
        reliable = QoSProfile(depth=1000)
        self.touch_pub = node.create_publisher(Bool, topics.HAND_TOUCH, reliable)
        self.looking_pub = node.create_publisher(Bool, topics.LOOKING_AT_ROBOT, reliable)
        self.expression_pub = node.create_publisher(wire.NaoqiExpression, topics.NAOQI_EXPRESSION, 10) \
            if p["face_characteristics"] else None
        if p["gaze_source"] == "perception":
            node.create_subscription(Gaze, topics.GAZING, self._on_gaze, QoSProfile(depth=50))
        # also with the tracker: a robot without ALTracker falls back to head pointing when it connects
        node.create_subscription(wire.FrameSignals, topics.FRAME_SIGNALS, self._on_signals, QoSProfile(depth=50))
        gaze = p["gaze_source"] == "naoqi"
        # a person who walks away while looking may send no stop: leaving ends their gaze too
        keys = [*HAND_KEYS, TOUCH_CHANGED] + ([GAZE_STARTS, GAZE_STOPS, PERSON_LEFT] if gaze else [])
        self.log_any = leveled_log(node.get_logger())  # usable from the action, link and poll threads alike
        self.link = NaoqiLink(self.url, p["user"], self._password, keys, self._on_event, self._on_connected,
                              self.log_any)
        self.link.start()
        self.worker = threading.Thread(target=self._work, name="naoqi-actions", daemon=True)
        self.worker.start()
        if self.expression_pub is not None:
            threading.Thread(target=self._poll_expressions, args=(p["face_characteristics_period_s"],),
                             name="naoqi-face", daemon=True).start()
        steady_timer(node, 1.0, self._watchdog)
        if gaze:
            # a state, not only its changes: perception holds a value naoqi_max_age_s (1 s), and a node started
            # late must learn it too; while NAOqi is away nothing is said, so it goes stale there
            steady_timer(node, LOOKING_REPUBLISH_S, self._republish_looking)
        self.log.info(f"naoqi backend: {self.url} (NAOqi {p['naoqi_version']}), look {self.options.look_mode}, "
                      f"wave {self.options.wave_style}, gaze from {p['gaze_source']}, "
                      f"arm collision protection {'DISABLED (opt-in)' if self.disable_protection else 'enabled'}")

    def _params(self, node: Node) -> dict[str, Any]:
        p = {
            "look_mode": declare(node, "look_mode", "", "tracker | head_pointing; empty = by naoqi_version"),
            "wave_style": declare(node, "wave_style", "keyframes", "keyframes (the reference's) | animation (Hey_1)"),
            "greeting": declare(node, "greeting", "Hello", "said while waving; empty = silent"),
            "offer_window_s": declare(node, "offer_window_s", 5.0, "seconds the hand is offered for a handshake"),
            "max_speed": declare(node, "max_speed", 0.3, "cap on every setAngles speed fraction (0.1-0.3 is safe)"),
            "gaze_source": declare(node, "gaze_source", "naoqi", "wave success from naoqi (ALGazeAnalysis) | "
                                   "perception (/humans/interactions/gazing)"),
            "face_characteristics": declare(node, "face_characteristics", False,
                                            "publish ALFaceCharacteristics' expression estimate"),
            "face_characteristics_period_s": declare(node, "face_characteristics_period_s", 0.5, "its poll period"),
            "disable_arm_collision_protection": declare(node, "disable_arm_collision_protection", False,
                                                        "opt in to what the reference did; restored on exit"),
            "autonomous_life": declare(node, "autonomous_life", "disabled",
                                       "state to set while running (restored on exit); empty = leave it"),
            "rest_on_exit": declare(node, "rest_on_exit", True, "call ALMotion.rest() when the bridge stops"),
            "idle_rest_s": declare(node, "idle_rest_s", 30.0, "watchdog: rest pose after this long without actions"),
            "handshake_min_interval_s": declare(node, "handshake_min_interval_s", 5.0,
                                                "reject a handshake sooner than this after the previous one"),
            "seed": declare(node, "seed", -1, "seed of the wait action's head targets (-1 = random)"),
        }
        self.url, user, self._password, version = declare_connection(node)
        p.update(user=user, naoqi_version=version)
        if p["gaze_source"] not in ("naoqi", "perception"):
            raise StartupError(f"pepper_bridge: gaze_source must be naoqi or perception, not {p['gaze_source']!r}")
        try:
            look = p["look_mode"] or ("tracker" if p["naoqi_version"] == "2.5" else "head_pointing")
            self.options = Options(look_mode=look, wave_style=p["wave_style"], greeting=p["greeting"],
                                   offer_window_s=p["offer_window_s"])
        except ValueError as error:
            raise StartupError(f"pepper_bridge: {error}") from None
        if not 0.05 <= p["max_speed"] <= 0.5:
            raise StartupError(f"pepper_bridge: max_speed must be within 0.05..0.5, not {p['max_speed']}")
        for name in ("face_characteristics_period_s", "idle_rest_s"):  # 0 would poll NAOqi or rest without pause
            if not p[name] > 0:
                raise StartupError(f"pepper_bridge: {name} must be > 0, not {p[name]}")
        if not p["handshake_min_interval_s"] >= 0:
            raise StartupError("pepper_bridge: handshake_min_interval_s must be >= 0, not "
                               f"{p['handshake_min_interval_s']}")
        if p["autonomous_life"] not in AUTONOMOUS_LIFE_STATES:  # NAOqi refuses others at every connection
            raise StartupError(f"pepper_bridge: autonomous_life must be one of {AUTONOMOUS_LIFE_STATES}, "
                               f"not {p['autonomous_life']!r}")
        self.disable_protection = p["disable_arm_collision_protection"]
        self.autonomous_life = p["autonomous_life"]
        self.previous_life = ""
        self.rest_on_exit = p["rest_on_exit"]
        self.idle_rest_s = p["idle_rest_s"]
        self.handshake_interval_s = p["handshake_min_interval_s"]
        return p

    # --- threads -> executor -------------------------------------------------------------------

    def _post(self, callback: Callable[[], None]) -> None:
        self.inbox.put(callback)
        self.wake.trigger()

    def _drain_inbox(self) -> None:
        while True:
            try:
                callback = self.inbox.get_nowait()
            except queue.Empty:
                return
            callback()

    def _status(self, command: RobotCommand, state: str, started_ns: int = 0, **fields: Any) -> None:
        status = Status(id=command.id, command=command.command, state=state,
                        stamp_ns=self.node.get_clock().now().nanoseconds, started_ns=started_ns,
                        backend=self.name, request=command.request, **fields)
        self._post(lambda: self.report(status))

    # --- NAOqi events (qi threads) ------------------------------------------------------------

    def _on_event(self, key: str, value: Any) -> None:
        if key in (GAZE_STARTS, GAZE_STOPS, PERSON_LEFT):  # the value is the person's id
            person = value if isinstance(value, (int, str)) else repr(value)
            looking = self.events.set_looking(key == GAZE_STARTS, person)
            self._post(lambda: self.looking_pub.publish(Bool(data=looking)))
            return
        changes = right_hand_changes(key, value)
        for sensor, pressed in changes:
            self.events.touch(sensor, pressed)
        if not any(pressed for _, pressed in changes):
            return
        job = self.current
        if job is not None and job.touch is not None:
            job.touch.touch()

    def _announce_touch(self, touched: bool) -> None:
        self._post(lambda: self.touch_pub.publish(Bool(data=touched)))

    def _on_gaze(self, msg: Gaze) -> None:
        """Mutual gaze is someone looking at the robot: the empty receiver (gazes between people do not count)."""
        if not msg.receiver:
            self.events.gaze_seen()

    def _on_signals(self, msg: wire.FrameSignals) -> None:
        try:
            signals = from_message(FrameSignals, msg)
        except RecordError:
            return  # perception's own topic; the agent reports malformed ones
        if signals.roi and signals.image_width and signals.image_height:
            arrival = time.monotonic()
            age_s = (self.node.get_clock().now().nanoseconds - signals.stamp_ns) / 1e9  # the frame's, to now
            taken = arrival - min(max(age_s, 0.0), FACE_FRESH_S)  # a stamp of another clock: at most this old
            self.latest_face = FaceBox(signals.roi, signals.image_width, signals.image_height, taken, arrival)

    def _fresh_face(self) -> tuple[list[int], int, int, float] | None:
        """(roi, width, height, when its frame was taken) of a box that arrived less than FACE_FRESH_S ago."""
        face = self.latest_face
        if face is None or time.monotonic() - face.arrival > FACE_FRESH_S:
            return None
        return face.roi, face.width, face.height, face.taken

    def _on_connected(self) -> None:
        """Runs after every (re)connection, before the link is ready: the robot's own limits, whether it
        serves ALTracker, and the session's safety settings."""
        self.events.forget_states()  # a stop or release while the link was down is lost
        motion = self.link.service("ALMotion")
        shipped = JointLimits.shipped()
        limits = shipped.narrowed({joint: motion.getLimits(joint)[0][:2] for joint in shipped.limits})
        options = self.options
        if options.look_mode == "tracker" and not self.link.has_service("ALTracker"):
            self.log_any("error", "ALTracker is not served (NAOqi 2.9?): look falls back to head pointing")
            options = replace(options, look_mode="head_pointing")
        self.setup = Setup(limits, options)  # one reference swap: a job sees the old setup or this one
        if self.autonomous_life and not self.previous_life:
            self.previous_life = self.link.service("ALAutonomousLife").getState()
        self._wake_up(None)
        if self.disable_protection:
            motion.setExternalCollisionProtectionEnabled("Arms", False)
            self.log_any("warn", "arm external-collision protection DISABLED (disable_arm_collision_protection)")

    def _wake_up(self, epoch: int | None) -> None:
        """Autonomous Life's state, then ``ALMotion.wakeUp`` (the robot stands up), through the gate, since
        both move the robot; while an emergency stop holds, they are left to the first action after the
        resume (a reconnection during a stop sends neither)."""
        try:
            if self.autonomous_life:
                self.gate.send(epoch, self.link.service("ALAutonomousLife").setState, self.autonomous_life).value()
            self.gate.send(epoch, self.link.service("ALMotion").wakeUp).value()
            self.wake_pending.clear()
        except Stopped:
            self.wake_pending.set()
            self.log_any("warn", "emergency stop active: the robot is woken up by the first action after the resume")

    # --- the action worker ----------------------------------------------------------------------

    def execute(self, command: RobotCommand) -> None:
        """Executor thread: queue the command, or reject it at once."""
        self.last_command = time.monotonic()
        if not self.link.ready.is_set():
            self._status(command, "rejected", detail=f"NAOqi not connected (reconnecting to {self.url})")
            return
        since = time.monotonic() - self.last_handshake_end
        if command.command == "handshake" and since < self.handshake_interval_s:
            self._status(command, "rejected", detail=f"handshake rate limit: {since:.1f} s since the last one, "
                                                     f"minimum {self.handshake_interval_s:g} s")
            return
        running = self.current
        if command.command == "reset" and running is not None:
            running.cancel.set()  # a reset preempts the running action
        self.jobs.put(Job(command, self.gate.epoch, TouchReport(self._announce_touch)))

    def _work(self) -> None:
        while True:
            job = self.jobs.get()
            if job is None:
                return
            self.current = job
            try:
                self._run(job)
            except Exception as error:  # noqa: BLE001 - a bug or an odd NAOqi reply must not end the worker,
                # which would leave every later command unanswered
                self.log_any("error", self.link.redact(f"action worker: {type(error).__name__}: {error}"))
                if job.command is not None:
                    self._status(job.command, "aborted", detail=self.link.redact(f"failed: {error}"))
            finally:
                self.current = None

    def _run(self, job: Job) -> None:
        setup = self.setup  # read once: a reconnection during the job does not change its limits
        body = NaoqiBody(self.link.service, setup.limits, self.gate, job.epoch, job.cancel, self.max_speed,
                         self.log.warning)
        if job.command is None:
            self._rest(body, f"watchdog: no action for {self.idle_rest_s:g} s, rest pose")
            return
        command = job.command
        started = self.node.get_clock().now().nanoseconds
        self._status(command, "started", started_ns=started)
        self.at_rest = False
        action = "reset" if command.command == "reset" else command.command
        try:
            if self.wake_pending.is_set():
                self._wake_up(job.epoch)
            outcome = Choreographer(body, self.events, setup.options, self._fresh_face, self.rng).run(action)
        except Cancelled:
            self._status(command, "aborted", started, detail="cut short (emergency stop or reset)")
            return
        except (NotConnected, RuntimeError) as error:
            self.link.note_failure(error)
            self._status(command, "aborted", started, detail=self.link.redact(f"NAOqi call failed: {error}"))
            return
        finally:
            if command.command == "handshake":
                self.last_handshake_end = time.monotonic()
            job.touch.end()
        self.at_rest = action == "reset"
        self.log_any("info", f"{command.command}: {outcome.detail}")
        self._status(command, "finished", started, hand_touch=outcome.hand_touch, eye_gaze=outcome.eye_gaze,
                     detail=outcome.detail)

    def _rest(self, body: NaoqiBody, why: str) -> None:
        try:
            rest_pose(body)
            self.at_rest = True
            self.log_any("info", why)
        except (Cancelled, NotConnected, RuntimeError) as error:
            self.log_any("error", self.link.redact(f"could not reach the rest pose: {error}"))

    def _republish_looking(self) -> None:
        if self.link.ready.is_set():
            self.looking_pub.publish(Bool(data=self.events.looking))

    def _watchdog(self) -> None:
        idle = time.monotonic() - self.last_command
        if (idle > self.idle_rest_s and not self.at_rest and self.current is None and self.jobs.empty()
                and self.link.ready.is_set()):
            self.at_rest = True  # one rest per idle period
            self.jobs.put(Job(None, self.gate.epoch))

    def _poll_expressions(self, period_s: float) -> None:
        while not self.link.stopping.wait(period_s):
            if not self.link.connected.is_set():
                continue
            try:
                memory = self.link.service("ALMemory")
                people = memory.getData("PeoplePerception/PeopleList")
                if not people:
                    continue
                person = int(people[0])
                self.link.service("ALFaceCharacteristics").analyzeFaceCharacteristics(person)
                values = memory.getData(f"PeoplePerception/Person/{person}/ExpressionProperties")
                record = NaoqiExpression(stamp_ns=self.node.get_clock().now().nanoseconds, person_id=person,
                                         properties=[float(v) for v in values])
                record.validate()
            except (NotConnected, RuntimeError, RecordError, TypeError, ValueError) as error:
                self.log_any("warn", self.link.redact(f"ALFaceCharacteristics: {error}"))
                continue
            self._post(lambda record=record: self.expression_pub.publish(to_message(record)))

    # --- safety -----------------------------------------------------------------------------------

    def stop(self) -> StopResult:
        """Emergency stop (executor thread): close the motion gate, end what already moves, arms to rest.

        Once the gate is closed nothing the worker or the link thread sends reaches NAOqi until
        :meth:`resume`; calls sent before it are killed by :func:`halt` even when NAOqi runs them
        after the first ``killAll``. The rest pose is the stop's own, last motion command.
        """
        unanswered = self.gate.close()
        job = self.current
        if job is not None:
            job.cancel.set()  # the worker leaves its action at once
        while not self.jobs.empty():
            try:
                self.jobs.get_nowait()
            except queue.Empty:
                break
        setup = self.setup
        try:
            motion = self.link.service("ALMotion")
            motion.killAll()
            self.link.service("ALTextToSpeech").stopAll()  # killAll does not end speech
            if setup.options.look_mode == "tracker":
                stop_face_tracking(self.link.service)  # the tracker would move the head again
            late = halt(motion, unanswered, HALT_TIMEOUT_S)
            motion.stopMove()
            if late:
                return StopResult(False, f"{len(late)} motion call(s) sent before the stop still unanswered after "
                                         f"{HALT_TIMEOUT_S:g} s: the robot may move; use its emergency button")
            rest = rest_targets()
            motion.setAngles(list(rest), [setup.limits.clamp(name, value) for name, value in rest.items()],
                             REST_SPEED)
            self.at_rest = True
            return StopResult(True, "all motion stopped, arms to rest")
        except (NotConnected, RuntimeError) as error:
            return StopResult(False, self.link.redact(f"motion could not be stopped through NAOqi: {error}"))

    def resume(self) -> None:
        """Open the gate again, for work queued from now on."""
        self.gate.open()

    def close(self) -> None:
        """Restore what the bridge changed: tracking, collision protection, rest, autonomous life; while an
        emergency stop holds, neither rest nor Autonomous Life (both move the robot)."""
        stopped = not self.gate.is_open
        self.gate.close()  # the worker's last action ends here; the calls below are the bridge's own
        job = self.current
        if job is not None:
            job.cancel.set()
        self.jobs.put(None)
        self.worker.join(5)
        if self.link.connected.is_set():
            try:
                if self.setup.options.look_mode == "tracker":
                    self.link.service("ALTracker").stopTracker()
                motion = self.link.service("ALMotion")
                if self.disable_protection:
                    motion.setExternalCollisionProtectionEnabled("Arms", True)
                if stopped:
                    self.log.warning("emergency stop active: the robot is left as the stop left it "
                                     "(no rest, Autonomous Life not restored)")
                else:
                    if self.rest_on_exit:
                        motion.rest()
                    if self.autonomous_life and self.previous_life:
                        self.link.service("ALAutonomousLife").setState(self.previous_life)
                self.log.info("robot restored: tracking stopped, collision protection on"
                              + ("" if stopped else f", rest, autonomous life {self.previous_life or 'unchanged'}"))
            except (NotConnected, RuntimeError) as error:
                self.log.error(self.link.redact(f"could not restore the robot on exit: {error}"))
        self.link.close()
