"""LiveSim (the sim_human node's core) and the SocialEnv refactor it relies on.

The node publishes exactly what LiveSim returns, so its clock, camera cadence, command lifecycle
and determinism are the contract the bridge and agent see; and the trainer's SocialEnv.step must
stay the same world as the live start_action/tick/finish_action path.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.live import NS, LiveSim, TickOutput
from socialdqn_common.actions import ACTIONS
from socialdqn_common.records import ActionStatus, GroundTruth, RobotCommand

START_NS = 1_700_000_000_000_000_000


def live(camera_rate_hz: float = 10.0, seed: int = 0, **config: object) -> LiveSim:
    return LiveSim(SimConfig(**config), camera_rate_hz=camera_rate_hz, seed=seed, start_ns=START_NS)


def run_until_finished(sim: LiveSim, limit: int = 500) -> tuple[list[TickOutput], ActionStatus]:
    """Tick until a status appears; returns the ticks and that status."""
    outputs = []
    for _ in range(limit):
        out = sim.tick()
        outputs.append(out)
        if out.statuses:
            (status,) = out.statuses
            return outputs, status
    raise AssertionError("the action never finished")


def test_rejects_non_positive_camera_rate() -> None:
    """A camera rate of 0 would never publish; fail at start-up."""
    with pytest.raises(ValueError, match="camera_rate_hz"):
        LiveSim(SimConfig(), camera_rate_hz=0)


def test_every_tick_is_a_frame_at_10_hz() -> None:
    """tick_s = 0.1 and 10 Hz: each tick yields a 240x320 uint8 frame and its ground truth, same stamp."""
    sim = live(10.0)
    for _ in range(15):
        out = sim.tick()
        assert out.frame is not None and out.truth is not None
        assert out.frame.shape == (240, 320) and out.frame.dtype == np.uint8
        assert isinstance(out.truth, GroundTruth)
        assert out.truth.stamp_ns == out.stamp_ns
        assert out.truth.human_id == sim.human_id
        assert GroundTruth.from_json(out.truth.to_json()) == out.truth  # publishable as is


@pytest.mark.parametrize(("style", "labels"), [("heldout", "recall"), ("flat", "distance")])
def test_every_ground_truth_names_the_style_that_drew_it_and_the_rule_that_labelled_it(style, labels) -> None:
    """So a bag of the session tells which domain its frames are from (socialdqn_data.dataset)."""
    sim = live(10.0, camera_style=style, face_labels=labels)
    truths = [sim.tick().truth for _ in range(3)]
    assert [(t.camera_style, t.face_labels) for t in truths] == [(style, labels)] * 3


def test_every_tenth_tick_is_a_frame_at_1_hz() -> None:
    """At 1 Hz only ticks 10, 20, 30 (1 s of simulated time apart) carry a frame."""
    sim = live(1.0)
    outputs = [sim.tick() for _ in range(30)]
    with_frame = [index for index, out in enumerate(outputs) if out.frame is not None]
    assert with_frame == [9, 19, 29]
    assert all((out.frame is None) == (out.truth is None) for out in outputs)
    assert [outputs[i].stamp_ns - START_NS for i in with_frame] == [NS, 2 * NS, 3 * NS]


def test_stamps_advance_by_tick_ns() -> None:
    """The simulated clock is monotonic and exact: start_ns + k * tick_ns, no float drift."""
    sim = live(1.0)
    assert sim.tick_ns == 100_000_000
    stamps = [sim.tick().stamp_ns for _ in range(200)]
    assert stamps == [START_NS + (k + 1) * sim.tick_ns for k in range(200)]
    assert sim.now_ns == stamps[-1]


def test_stamps_keep_advancing_across_reset() -> None:
    """A reset restarts the env's episode clock, never the published one."""
    sim = live(1.0)
    for _ in range(5):
        sim.tick()
    before = sim.now_ns
    sim.handle(RobotCommand(id="r", command="reset"))
    assert sim.tick().stamp_ns == before + sim.tick_ns


@pytest.mark.parametrize("name", ACTIONS)
def test_action_started_then_finished(name: str) -> None:
    """started now, then finished with started_ns = the start stamp, lasting at least action_min_duration_s."""
    sim = live(1.0, seed=3)
    for _ in range(7):  # not at the very beginning of the episode clock
        sim.tick()
    start = sim.now_ns
    (started,) = sim.handle(RobotCommand(id="a1", command=name))
    assert (started.id, started.command, started.state) == ("a1", name, "started")
    assert started.stamp_ns == start and started.started_ns == start and started.backend == "sim"
    _, finished = run_until_finished(sim)
    assert (finished.id, finished.command, finished.state) == ("a1", name, "finished")
    assert finished.started_ns == start
    assert finished.stamp_ns - finished.started_ns >= round(sim.env.config.action_min_duration_s * NS)
    assert sim.command is None
    assert ActionStatus.from_json(finished.to_json()) == finished


def test_action_lasts_exactly_min_duration_without_touch() -> None:
    """A wave ends on the first tick at its minimum duration (no early or late finish from float time)."""
    sim = live(1.0, seed=1)
    sim.handle(RobotCommand(id="w", command="wave"))
    _, finished = run_until_finished(sim)
    assert finished.stamp_ns - finished.started_ns == round(sim.env.config.action_min_duration_s * NS)


def test_second_action_while_busy_is_rejected() -> None:
    """One action at a time: the second is rejected with a busy detail and the first runs on."""
    sim = live(1.0)
    sim.handle(RobotCommand(id="a1", command="look"))
    sim.tick()
    (rejected,) = sim.handle(RobotCommand(id="a2", command="wave"))
    assert (rejected.id, rejected.command, rejected.state) == ("a2", "wave", "rejected")
    assert "busy" in rejected.detail and "look" in rejected.detail
    assert sim.command is not None and sim.command.id == "a1"
    _, finished = run_until_finished(sim)
    assert finished.id == "a1"


def test_reset_preempts_running_action() -> None:
    """A reset aborts the running action, then starts and finishes itself at once, echoing its request."""
    sim = live(1.0, seed=2)
    old_human = sim.human_id
    sim.handle(RobotCommand(id="a1", command="handshake"))
    for _ in range(5):
        assert not sim.tick().statuses
    statuses = sim.handle(RobotCommand(id="r1", command="reset", request="agent-x/ep2"))
    assert [(s.id, s.command, s.state) for s in statuses] == [
        ("a1", "handshake", "aborted"), ("r1", "reset", "started"), ("r1", "reset", "finished")]
    aborted, started, finished = statuses
    assert "reset" in aborted.detail
    assert started.request == finished.request == "agent-x/ep2"
    assert started.stamp_ns == finished.stamp_ns == finished.started_ns == sim.now_ns
    assert sim.command is None
    assert sim.human_id != old_human
    # the aborted action never reports again
    assert not any(sim.tick().statuses for _ in range(100))


def test_reset_when_idle_has_no_abort() -> None:
    """Without a running action a reset is just started + finished."""
    sim = live(1.0)
    statuses = sim.handle(RobotCommand(id="r", command="reset", request="q"))
    assert [s.state for s in statuses] == ["started", "finished"]


def test_action_after_reset_runs() -> None:
    """After a reset the sim accepts a new action (it is not left busy)."""
    sim = live(1.0)
    sim.handle(RobotCommand(id="a1", command="wave"))
    sim.handle(RobotCommand(id="r", command="reset"))
    (started,) = sim.handle(RobotCommand(id="a2", command="wait"))
    assert started.state == "started"
    _, finished = run_until_finished(sim)
    assert finished.id == "a2"


def test_human_id_starts_with_a_letter_and_changes_on_reset() -> None:
    """A REP-155 id must be a valid name component (leading letter), and each episode is a new person."""
    sim = live(1.0, seed=4)
    ids = [sim.human_id]
    for index in range(5):
        sim.handle(RobotCommand(id=f"r{index}", command="reset"))
        ids.append(sim.human_id)
    assert all(human_id[0].isalpha() and human_id.isalnum() for human_id in ids)
    assert len(set(ids)) == len(ids)


def scripted_run(seed: int) -> list[tuple]:
    """Frames, truths and statuses of a fixed command script."""
    sim = live(10.0, seed=seed)
    script = {0: "look", 40: "wave", 45: "handshake", 80: "reset", 81: "handshake"}
    trace = [sim.human_id]
    for index in range(120):
        if index in script:
            command = script[index]
            trace.extend(s.to_json() for s in sim.handle(RobotCommand(id=f"c{index}", command=command)))
        out = sim.tick()
        trace.append((out.frame.tobytes(), out.truth.to_json(), [s.to_json() for s in out.statuses], out.hand_touch))
    return trace


def test_same_seed_is_deterministic() -> None:
    """Same seed and commands -> identical frames, truths and statuses (reproducible live runs)."""
    assert scripted_run(11) == scripted_run(11)


def test_different_seed_differs() -> None:
    """The seed actually matters (a different human)."""
    assert scripted_run(11) != scripted_run(12)


# --- SocialEnv.step vs the live path ---


def replay(env: SocialEnv, action: int) -> tuple[bool, bool]:
    """One action through the tick-level API the live node uses."""
    env.start_action(ACTIONS[action])
    while not env.action_done():
        env.tick()
    return env.finish_action()


@pytest.mark.parametrize("action", range(len(ACTIONS)))
def test_step_matches_live_path_from_seed(action: int) -> None:
    """From the same seed, step() and start_action/tick/action_done/finish_action give the same events."""
    for seed in range(8):
        stepped, replayed = SocialEnv(SimConfig()), SocialEnv(SimConfig())
        stepped.reset(seed=seed)
        replayed.reset(seed=seed)
        _, _, _, _, info = stepped.step(action)
        assert replay(replayed, action) == (info["hand_touch"], info["eye_gaze"]), seed


def test_step_matches_live_path_over_episodes() -> None:
    """Step after step (copying the env before each), the two paths agree, including touches and gazes."""
    seen: set[tuple[bool, bool]] = set()
    for seed in range(10):
        env = SocialEnv(SimConfig(emotion_override="positive"))
        env.reset(seed=seed)
        for index in range(6):
            action = (1, 2, 3)[index % 3]  # look, wave, handshake
            twin = copy.deepcopy(env)
            _, _, terminated, truncated, info = env.step(action)
            events = replay(twin, action)
            assert events == (info["hand_touch"], info["eye_gaze"]), (seed, index)
            seen.add(events)
            if terminated or truncated:
                break
    assert (True, True) in seen and (False, True) in seen  # the comparison was not vacuous
