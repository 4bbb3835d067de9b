"""The agent node's interaction loop, without ROS: the gym loop of ``train.py`` driven by messages.

An episode starts with a reset request. After the reset (or an action) finishes, the next state
is 8 camera frames taken ``frame_interval_s`` apart by their header stamps, each with the face
label perception gave it. The Q-network then chooses an action; once that action finishes and
the next state is complete, the step is reported with its reward from the shared
:func:`socialdqn_common.reward.step_outcome`. Watchdogs on the wall clock cover everything that can go
quiet: no answer to a reset or an action, or input that stops (then the agent waits, warns and
starts over rather than acting on old frames).
"""

from __future__ import annotations

from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from hri_perception.expressions import UnknownExpression, label_for
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import CLASS_NAMES, majority_class, one_hot
from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest, FrameSignals, StateRecord, StepRecord
from socialdqn_common.reward import RewardTable, step_outcome
from socialdqn_common.state import FRAME_INTERVAL_S, FRAME_SIZE, FRAMES, MAX_STEPS, to_network_frame

from socialdqn_agent.policy import SAFE_ACTION, Decision, Policy

RESETTING, COLLECTING, ACTING = "resetting", "collecting", "acting"
MAX_LABELS = 512
RECENT_FRAMES = 64  # frames kept in case an action's finished status arrives after them


@dataclass
class LoopConfig:
    frame_interval_s: float = FRAME_INTERVAL_S
    frames_per_state: int = FRAMES
    frame_size: int = FRAME_SIZE
    max_steps: int = MAX_STEPS
    num_emotion_classes: int = 4
    stale_timeout_s: float = 3.0  # wall seconds without usable input while collecting
    action_timeout_s: float = 20.0  # wall seconds without an action finishing
    reset_timeout_s: float = 5.0  # wall seconds without an answer to a reset (then it is sent again)
    tolerance_s: float = 0.05  # half a simulator tick: a frame this early still counts

    def __post_init__(self) -> None:
        if min(self.frame_interval_s, self.stale_timeout_s, self.action_timeout_s, self.reset_timeout_s) <= 0:
            raise ValueError("frame_interval_s and the stale, action and reset timeouts must be > 0")
        if self.max_steps < 1 or self.num_emotion_classes not in CLASS_NAMES:
            raise ValueError(f"max_steps must be >= 1 and num_emotion_classes one of {tuple(CLASS_NAMES)}")


@dataclass
class Pending:
    """An action in flight, with the state it was chosen on (None for a stale-input wait)."""

    name: str
    decision: Decision
    state: StateRecord | None = None
    command_id: str = ""  # ours, echoed as ``request`` in the action's statuses
    action_id: str = ""  # the bridge's
    started_ns: int = 0
    finished: ActionStatus | None = None


@dataclass
class Callbacks:
    publish_action: Callable[[ActionCommand, Decision], None]
    publish_episode: Callable[[EpisodeRequest], None]
    publish_step: Callable[[StepRecord], None]
    log: Callable[[str, str], None]  # (level, message)


@dataclass
class _Collection:
    next_target_ns: int
    stamps: list[int] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)


class AgentLoop:
    def __init__(self, config: LoopConfig, policy: Policy, rewards: RewardTable, callbacks: Callbacks,
                 token: str) -> None:
        self.config = config
        self.policy = policy
        self.rewards = rewards
        self.out = callbacks
        self.token = token
        self.classes = CLASS_NAMES[config.num_emotion_classes]
        self.interval_ns = round(config.frame_interval_s * 1e9)
        self.tolerance_ns = round(config.tolerance_s * 1e9)
        self.labels: OrderedDict[int, str] = OrderedDict()
        self.episode = 0
        self.step = 0
        self.phase = RESETTING
        self.phase_since = 0.0
        self.request: EpisodeRequest | None = None
        self.refusal = ""  # why the bridge last refused our reset ("" = it did not)
        self.commands = 0
        self.pending: Pending | None = None
        self.collection: _Collection | None = None
        self.recent: deque[tuple[int, np.ndarray]] = deque(maxlen=RECENT_FRAMES)
        self.newest_frame_ns = -1
        self.last_input = 0.0  # wall time the camera last delivered a newer frame
        self.frames_complete_at: float | None = None
        self.newest_label_ns = -1
        self.missing_labels = 0  # frames whose signals perception never published (e.g. it dropped the image)

    # --- episode control ---
    def start(self, wall: float) -> None:
        self.request_reset("start", wall)

    def request_reset(self, reason: str, wall: float) -> None:
        self.episode += 1
        self.step = 0
        self.pending = None
        self.collection = None
        self.newest_label_ns = -1  # a restarted simulator's clock may begin earlier ...
        self.newest_frame_ns = -1
        self.recent.clear()
        self.labels.clear()  # ... and stamp its frames as the old one did: never another person's labels
        self.phase, self.phase_since = RESETTING, wall
        self.refusal = ""
        self.request = EpisodeRequest(request=f"{self.token}:{self.episode}", episode=self.episode, reason=reason,
                                      agent=self.token)
        self.out.publish_episode(self.request)

    # --- inputs ---
    def on_status(self, status: ActionStatus, wall: float) -> None:
        """Statuses are matched on the id of our own request, so an earlier command's late status, or
        another agent's, is never taken for the current one's."""
        if self.phase == RESETTING:
            if self.request is not None and status.request == self.request.request:
                self._on_reset_status(status, wall)
            return
        pending = self.pending
        if self.phase != ACTING or pending is None or status.request != pending.command_id:
            return
        if status.state == "started":
            pending.action_id, pending.started_ns = status.id, status.stamp_ns
        elif status.state == "finished":
            if pending.state is None:  # the stale-input wait is over: start afresh
                self.request_reset("stale input", wall)
                return
            pending.action_id = pending.action_id or status.id  # its started status may have been lost
            pending.started_ns = pending.started_ns or status.started_ns
            pending.finished = status
            self._begin_collecting(status.stamp_ns, wall)
        else:
            self.out.log("warn", f"{pending.name} {status.state} by the bridge ({status.detail}); new episode")
            self.request_reset(f"action {status.state}", wall)

    def _on_reset_status(self, status: ActionStatus, wall: float) -> None:
        if status.state == "finished":
            self._begin_collecting(status.stamp_ns, wall)
        elif status.state in ("rejected", "aborted") and status.detail != self.refusal:
            # e.g. another agent drives the robot, or an emergency stop: said once, then asked again quietly
            self.refusal = status.detail
            self.out.log("error", f"the bridge refused our reset: {status.detail}; asking again every "
                                  f"{self.config.reset_timeout_s:g} s")

    def wants_frame(self, stamp_ns: int) -> bool:
        c = self.collection
        return (self.phase == COLLECTING and c is not None and len(c.stamps) < self.config.frames_per_state
                and stamp_ns + self.tolerance_ns >= c.next_target_ns)

    def add_frame(self, stamp_ns: int, gray: np.ndarray, wall: float) -> None:
        """Every valid camera frame, as (H, W) uint8 grey: kept briefly, taken when a state needs it."""
        if stamp_ns > self.newest_frame_ns:
            self.newest_frame_ns, self.last_input = stamp_ns, wall
        self.recent.append((stamp_ns, gray))
        if self.wants_frame(stamp_ns):
            self._take(stamp_ns, gray, wall)

    def _take(self, stamp_ns: int, gray: np.ndarray, wall: float) -> None:
        c = self.collection
        c.stamps.append(stamp_ns)
        c.frames.append(to_network_frame(gray, self.config.frame_size))
        late = stamp_ns > c.next_target_ns + self.interval_ns // 2
        c.next_target_ns = (stamp_ns if late else c.next_target_ns) + self.interval_ns  # re-anchor after a gap
        if len(c.stamps) == self.config.frames_per_state:
            self.frames_complete_at = wall
        self._try_complete(wall)

    def on_signals(self, signals: FrameSignals, wall: float) -> str | None:
        """Store the frame's face label; returns an error message when the expression is unknown."""
        error = None
        try:
            label = label_for(signals.expression)
        except UnknownExpression as exc:
            label, error = "", str(exc)  # majority_class drops labels it does not know
        self.labels[signals.stamp_ns] = label
        self.newest_label_ns = max(self.newest_label_ns, signals.stamp_ns)
        while len(self.labels) > MAX_LABELS:
            self.labels.popitem(last=False)
        if self.phase == COLLECTING and self.collection and self.collection.stamps:
            self._try_complete(wall)
        return error

    def watchdog(self, wall: float) -> None:
        waited = wall - self.phase_since
        if self.phase == RESETTING and waited > self.config.reset_timeout_s:
            if self.refusal:  # the same request again: a refused episode never began
                self.phase_since = wall
                self.out.publish_episode(self.request)
                return
            self.out.log("warn", f"no answer to the reset after {waited:.1f} s (bridge or simulator down?); retrying")
            self.request_reset("reset timed out", wall)
        elif self.phase == ACTING and waited > self.config.action_timeout_s:
            self.out.log("warn", f"{self.pending.name} unfinished after {waited:.1f} s; new episode")
            self.request_reset("action timed out", wall)
        elif self.phase == COLLECTING and self._stale(wall):
            self.out.log("warn", f"stale input: {self._stale(wall)} for more than {self.config.stale_timeout_s:g} s; "
                                 f"publishing wait, then a new episode")
            decision = Decision(SAFE_ACTION, [], 0.0, False, fallback="stale input")
            self._publish(Pending(ACTIONS[SAFE_ACTION], decision), wall)

    # --- internals ---
    def _stale(self, wall: float) -> str:
        """Why the input is stale ("" = it is not): the camera stopped, or perception did."""
        limit = self.config.stale_timeout_s
        if self.frames_complete_at is not None and wall - self.frames_complete_at > limit:
            return "no face signals for the state's frames"
        if wall - self.last_input > limit:
            return "no new camera frame"
        return ""

    def _begin_collecting(self, after_ns: int, wall: float) -> None:
        self.phase, self.phase_since = COLLECTING, wall
        self.last_input = max(self.last_input, wall)  # the timeout counts from here at the earliest
        self.frames_complete_at = None
        self.collection = _Collection(after_ns + self.interval_ns)
        for stamp_ns, gray in list(self.recent):  # frames that arrived before this status did
            if self.wants_frame(stamp_ns):
                self._take(stamp_ns, gray, wall)

    def _try_complete(self, wall: float) -> None:
        c = self.collection
        for stamp in c.stamps:
            if stamp not in self.labels and stamp < self.newest_label_ns:  # signals arrive in stamp order
                self.labels[stamp] = ""  # never coming: an unknown label, which the majority ignores
                self.missing_labels += 1
        if len(c.stamps) < self.config.frames_per_state or any(s not in self.labels for s in c.stamps):
            return
        labels = [self.labels[s] for s in c.stamps]
        emotion_index = majority_class(labels, self.config.num_emotion_classes)
        state = StateRecord(stamps_ns=list(c.stamps), labels=labels, emotion=emotion_index)
        frames = np.stack(c.frames)
        self.collection = None
        pending = self.pending
        if pending is not None and pending.finished is not None and self._report(pending, state):
            self.request_reset("episode end", wall)
            return
        decision = self.policy.decide(frames, one_hot(emotion_index, self.config.num_emotion_classes))
        if decision.fallback:
            self.out.log("error", f"{decision.fallback} from the network; acting {ACTIONS[decision.action]}")
        self.step += 1
        self._publish(Pending(ACTIONS[decision.action], decision, state), wall)

    def _publish(self, pending: Pending, wall: float) -> None:
        self.commands += 1
        pending.command_id = f"{self.token}-{self.commands}"
        self.pending = pending
        self.phase, self.phase_since = ACTING, wall
        self.out.publish_action(ActionCommand(id=pending.command_id, action=pending.name, agent=self.token),
                                pending.decision)

    def _report(self, pending: Pending, next_state: StateRecord) -> bool:
        """Publish the finished step; True when it ended the episode."""
        status = pending.finished
        outcome = step_outcome(self.rewards, pending.name, status.hand_touch, status.eye_gaze, self.step,
                               self.config.max_steps)
        decision = pending.decision
        self.out.publish_step(StepRecord(
            run=self.token, episode=self.episode, step=self.step, emotion_classes=list(self.classes),
            state=pending.state,
            action=pending.name, q_values=decision.q_values, epsilon=decision.epsilon, explored=decision.explored,
            fallback=decision.fallback, action_id=pending.action_id, started_ns=pending.started_ns,
            finished_ns=status.stamp_ns, hand_touch=status.hand_touch, eye_gaze=status.eye_gaze,
            action_reward=outcome.action_reward, timeout_penalty=outcome.timeout_penalty, reward=outcome.reward,
            terminated=outcome.terminated, truncated=outcome.truncated, next_state=next_state))
        return outcome.terminated or outcome.truncated
