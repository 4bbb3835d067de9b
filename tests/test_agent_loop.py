"""The agent node's loop without ROS: frame selection by stamp, steps, episode ends and watchdogs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from socialdqn_agent.agent_loop import ACTING, COLLECTING, RESETTING, AgentLoop, Callbacks, LoopConfig
from socialdqn_agent.policy import Decision, EpsilonSchedule, Policy
from socialdqn_common.records import ActionCommand, ActionStatus, FrameSignals
from socialdqn_common.reward import RewardTable

S = 1_000_000_000


class ConstantNet(torch.nn.Module):
    """Q-values fixed by the test; records the emotion it was given."""

    def __init__(self, q: list[float]) -> None:
        super().__init__()
        self.q = torch.tensor([q], dtype=torch.float32)
        self.seen: list[np.ndarray] = []

    def forward(self, frames: torch.Tensor, emotion: torch.Tensor) -> torch.Tensor:
        assert frames.dtype == torch.uint8 and frames.shape == (1, 8, 198, 198)
        self.seen.append(emotion.numpy()[0])
        return self.q


class Harness:
    def __init__(self, q=(0.0, 0.0, 0.0, 1.0), **config) -> None:
        self.net = ConstantNet(list(q))
        self.commands: list[ActionCommand] = []
        self.episodes: list = []
        self.steps: list = []
        self.logs: list[tuple[str, str]] = []
        callbacks = Callbacks(lambda command, d: self.commands.append(command), self.episodes.append,
                              self.steps.append, lambda level, text: self.logs.append((level, text)))
        self.loop = AgentLoop(LoopConfig(**config), Policy(self.net, EpsilonSchedule()), RewardTable(), callbacks,
                              token="atest")
        self.wall = 0.0
        self.now = 100 * S
        self.counter = 0

    @property
    def actions(self) -> list[str]:
        return [command.action for command in self.commands]

    def status(self, command: str, state: str, **extra) -> None:
        """A bridge status; an action's answers the agent's latest command unless ``request`` says otherwise."""
        extra.setdefault("request", self.commands[-1].id if command != "reset" and self.commands else "")
        self.loop.on_status(ActionStatus(id=extra.pop("id", f"b-{self.counter}"), command=command, state=state,
                                         stamp_ns=self.now, **extra), self.wall)

    def reset(self) -> None:
        self.status("reset", "finished", request=self.loop.request.request)

    def frames(self, seconds: float, expression: str = "happy", step_s: float = 0.1) -> None:
        """Camera frames and their signals every ``step_s`` of sim time."""
        for _ in range(round(seconds / step_s)):
            self.now += round(step_s * S)
            self.wall += 0.01
            self.loop.add_frame(self.now, np.full((240, 320), 100, np.uint8), self.wall)
            face = "f1" if expression else ""
            self.loop.on_signals(FrameSignals(stamp_ns=self.now, face_id=face, expression=expression), self.wall)

    def run_action(self, hand_touch: bool = False, eye_gaze: bool = False) -> None:
        name = self.actions[-1]
        self.counter += 1
        self.status(name, "started")
        self.now += 3 * S
        self.status(name, "finished", hand_touch=hand_touch, eye_gaze=eye_gaze)


def test_state_is_eight_frames_one_second_apart_after_the_reset() -> None:
    h = Harness()
    h.loop.start(0.0)
    assert h.loop.phase == RESETTING and h.episodes[0].request == "atest:1" and h.episodes[0].agent == "atest"
    h.status("reset", "finished", request="someone-else:1")  # not ours: ignored
    assert h.loop.phase == RESETTING
    reset_at = h.now
    h.reset()
    assert h.loop.phase == COLLECTING
    h.frames(7.5)
    assert h.actions == []  # 7 frames so far
    h.frames(0.5)
    assert h.actions == ["handshake"]
    h.run_action(hand_touch=False)
    h.frames(8.0)
    (record,) = h.steps
    assert record.state.stamps_ns == [reset_at + k * S for k in range(1, 9)]
    assert record.state.labels == ["happiness"] * 8 and record.state.emotion == 2  # positive
    np.testing.assert_array_equal(h.net.seen[0], [0, 0, 1, 0])
    assert record.reward == pytest.approx(-0.2) and not record.terminated
    assert record.next_state.stamps_ns[0] == record.finished_ns + S


def test_successful_handshake_ends_the_episode_with_the_shared_reward() -> None:
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    h.frames(8.0)
    h.run_action(hand_touch=True)
    h.frames(8.0)
    (record,) = h.steps
    assert (record.reward, record.terminated, record.truncated) == (1.0, True, False)  # Table 1: touched
    assert h.loop.phase == RESETTING and len(h.episodes) == 2  # next episode requested


def test_time_out_after_max_steps_adds_the_penalty() -> None:
    h = Harness(q=(1.0, 0.0, 0.0, 0.0), max_steps=3)
    h.loop.start(0.0)
    h.reset()
    h.frames(8.0)
    for _ in range(3):
        h.run_action()
        h.frames(8.0)
    assert [r.step for r in h.steps] == [1, 2, 3]
    assert h.steps[-1].truncated and h.steps[-1].reward == pytest.approx(-1.0)
    assert not any(r.truncated for r in h.steps[:-1])
    assert h.loop.phase == RESETTING


def test_no_face_frames_give_the_no_face_class() -> None:
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    h.frames(8.0, expression="")
    np.testing.assert_array_equal(h.net.seen[0], [1, 0, 0, 0])


def test_unknown_expression_is_reported_and_dropped_from_the_majority() -> None:
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    error = h.loop.on_signals(FrameSignals(stamp_ns=1, face_id="f1", expression="grumpy"), 0.0)
    assert "grumpy" in error


def test_stale_input_publishes_wait_then_starts_a_new_episode() -> None:
    h = Harness(stale_timeout_s=2.0)
    h.loop.start(0.0)
    h.reset()
    h.frames(3.0)
    h.loop.watchdog(h.wall + 2.5)
    assert h.actions == ["wait"] and any("stale input" in text for _, text in h.logs)
    h.run_action()
    assert h.loop.phase == RESETTING and h.steps == []  # the stale wait is not a transition


def test_non_finite_q_values_fall_back_to_wait() -> None:
    h = Harness(q=(float("nan"), 0.0, 0.0, 1.0))
    h.loop.start(0.0)
    h.reset()
    h.frames(8.0)
    assert h.actions == ["wait"] and ("error", "non-finite Q-values from the network; acting wait") in h.logs
    h.run_action()
    h.frames(8.0)
    assert h.steps[0].fallback == "non-finite Q-values" and h.steps[0].q_values == []


def test_rejected_or_unanswered_actions_start_a_new_episode() -> None:
    h = Harness(action_timeout_s=5.0, reset_timeout_s=1.0)
    h.loop.start(0.0)
    h.loop.watchdog(1.5)  # nobody answered the reset
    assert len(h.episodes) == 2
    h.reset()
    h.frames(8.0)
    h.status("handshake", "rejected", detail="busy")
    assert h.loop.phase == RESETTING and len(h.episodes) == 3
    h.reset()
    h.frames(8.0)
    h.loop.watchdog(h.wall + 6.0)
    assert h.loop.phase == RESETTING and len(h.episodes) == 4


def test_frames_older_than_the_action_end_are_ignored() -> None:
    """A restarted simulator's clock starts earlier: its frames never complete a state of the old one."""
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    h.now -= 50 * S
    h.frames(8.0)
    assert h.actions == [] and h.loop.phase == COLLECTING


def test_a_restarted_simulators_frames_never_take_the_old_runs_labels() -> None:
    """A simulator restarted from the same clock stamps its frames as before: the labels of those stamps
    from the old run (another person, angry) must not complete the new person's state."""
    h = Harness()
    h.loop.start(0.0)
    base = h.now
    h.reset()
    h.frames(9.0, expression="angry")
    assert h.actions == ["handshake"]
    h.loop.request_reset("simulator restarted", h.wall)
    h.now = base
    h.reset()
    stamps = []
    for _ in range(90):  # the new run's frames, their signals not here yet (perception lags)
        h.now += S // 10
        h.wall += 0.01
        h.loop.add_frame(h.now, np.full((240, 320), 100, np.uint8), h.wall)
        stamps.append(h.now)
    assert h.actions == ["handshake"]  # no state yet: its labels are unknown
    for stamp in stamps:
        h.loop.on_signals(FrameSignals(stamp_ns=stamp, face_id="f2", expression="happy"), h.wall)
    assert len(h.actions) == 2
    np.testing.assert_array_equal(h.net.seen[-1], [0, 0, 1, 0])  # positive, as the new person is


def test_every_command_has_its_own_id_and_a_stale_status_is_ignored() -> None:
    """Two handshakes in a row: the first one's statuses, delivered again late, must not end the second."""
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    h.frames(8.0)
    first = h.commands[0]
    assert (first.action, first.agent) == ("handshake", "atest") and first.id.startswith("atest")
    h.status("handshake", "started", id="b-1")
    h.now += 3 * S
    h.status("handshake", "finished", id="b-1")
    h.frames(8.0)
    second = h.commands[1]
    assert second.action == "handshake" and second.id != first.id
    for state in ("started", "finished"):  # the first command's statuses again, and another agent's
        h.status("handshake", state, id="b-1", request=first.id)
        h.status("handshake", state, id="x-9", request="aother-1")
    assert h.loop.phase == ACTING
    h.status("handshake", "started", id="b-2")
    h.now += 3 * S
    h.status("handshake", "finished", id="b-2")
    assert h.loop.phase == COLLECTING
    h.frames(8.0)
    assert [(r.step, r.action_id) for r in h.steps] == [(1, "b-1"), (2, "b-2")]


def test_a_refused_reset_is_said_once_and_the_same_request_asked_again() -> None:
    """Another agent drives the robot: the bridge rejects our reset; we neither spam nor skip episodes."""
    h = Harness(reset_timeout_s=1.0)
    h.loop.start(0.0)
    for k in range(3):
        h.status("reset", "rejected", request="atest:1", detail="agent aother drives this robot")
        h.loop.watchdog(1.5 * (k + 1))
    assert [e.request for e in h.episodes] == ["atest:1"] * 4
    assert [level for level, _ in h.logs] == ["error"] and "aother drives this robot" in h.logs[0][1]
    h.status("reset", "finished", request="atest:1")
    assert h.loop.phase == COLLECTING and h.loop.episode == 1


def test_epsilon_schedule_is_linear_and_validated() -> None:
    schedule = EpsilonSchedule(1.0, 0.05, 100)
    assert schedule.value(0) == 1.0 and schedule.value(50) == pytest.approx(0.525)
    assert schedule.value(500) == pytest.approx(0.05)
    with pytest.raises(ValueError):
        EpsilonSchedule(1.5)


def test_exploring_policy_still_reports_q_values() -> None:
    policy = Policy(ConstantNet([0.0, 1.0, 0.0, 0.0]), EpsilonSchedule(1.0), seed=3)
    decisions: list[Decision] = [policy.decide(np.zeros((8, 198, 198), np.uint8), np.eye(4, dtype=np.float32)[0])
                                 for _ in range(40)]
    assert all(d.explored and d.q_values == [0.0, 1.0, 0.0, 0.0] for d in decisions)
    assert len({d.action for d in decisions}) == 4


def test_a_frame_perception_never_labelled_counts_as_unknown() -> None:
    """Perception dropped an image the agent got: later signals show its label is never coming."""
    h = Harness()
    h.loop.start(0.0)
    h.reset()
    h.now += S
    h.loop.add_frame(h.now, np.zeros((240, 320), np.uint8), h.wall)  # frame 1, its signal lost
    h.frames(7.0)
    assert h.actions == ["handshake"] and h.loop.missing_labels == 1
    h.run_action()
    h.frames(8.0)
    assert h.steps[0].state.labels == [""] + ["happiness"] * 7 and h.steps[0].state.emotion == 2


def test_frames_that_arrive_before_the_finished_status_are_still_used() -> None:
    """Topics are not ordered: at high rates the first frames after an action can beat its status."""
    h = Harness()
    h.loop.start(0.0)
    reset_at = h.now
    request = h.loop.request.request
    h.frames(2.5)  # frames 1 s and 2 s after the reset arrive first ...
    h.loop.on_status(ActionStatus(id="r", command="reset", state="finished", stamp_ns=reset_at, request=request),
                     h.wall)  # ... then the reset's status
    h.frames(6.0)
    assert h.actions == ["handshake"]
    h.run_action()
    h.frames(8.0)
    assert h.steps[0].state.stamps_ns == [reset_at + k * S for k in range(1, 9)]


def test_silent_perception_is_stale_input_too() -> None:
    h = Harness(stale_timeout_s=2.0)
    h.loop.start(0.0)
    h.reset()
    for _ in range(90):  # camera alive, perception silent
        h.now += S // 10
        h.wall += 0.01
        h.loop.add_frame(h.now, np.zeros((240, 320), np.uint8), h.wall)
    h.loop.watchdog(h.wall + 2.5)
    assert h.actions == ["wait"] and any("no face signals" in text for _, text in h.logs)
