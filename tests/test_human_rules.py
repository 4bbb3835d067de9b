"""One test per gating, decision, reaction, face and robot-focus rule of ``docs/human-model.md``."""

from __future__ import annotations

import math
import random
from collections.abc import Callable

import pytest
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.human import Reaction, SimHuman
from sim_human.robot import SimRobot
from sim_human.tables import DECISIONS, EMOTION_GROUPS, PERCEIVED_ACTIONS, TABLE_MODES, ReactionTables
from sim_human.world import DEFAULT_ROUTE, WAYPOINTS, TaskCommand, bearing_to, distance, wrap_angle
from socialdqn_common.emotions import GROUP_TO_EKMAN, NO_FACE
from socialdqn_common.reward import RewardTable, action_reward

DT = 0.1


def fixed_tables(default: str, **by_action: str) -> ReactionTables:
    """Tables whose draw always returns one decision per perceived action (``default`` otherwise)."""

    def row(decision: str) -> tuple[float, ...]:
        return tuple(100.0 if d == decision else 0.0 for d in DECISIONS)

    rows = [row(by_action.get(PERCEIVED_ACTIONS[i // 3], default)) for i in range(12)]
    return ReactionTables({g: {m: list(rows) for m in TABLE_MODES} for g in EMOTION_GROUPS})


class Scene:
    """A robot and a human ticked by hand (the robot only when asked), in simulated time."""

    def __init__(
        self,
        tables: ReactionTables,
        xy: tuple[float, float] = (1.5, 0.0),
        yaw: float = math.pi,
        route: tuple[TaskCommand, ...] = DEFAULT_ROUTE,
    ) -> None:
        self.config = SimConfig()
        self.robot = SimRobot(self.config, random.Random(0))
        self.human = SimHuman(self.config, tables, random.Random(1), route=route)
        self.human.reset(xy, yaw, "neutral")
        self.now = 0.0

    def act(self, action: str, focused: bool = True) -> None:
        self.robot.start_action(action, self.now)
        self.robot.focused = focused

    def tick(self, count: int = 1, robot: bool = False) -> None:
        for _ in range(count):
            self.now += DT
            if robot:
                self.robot.tick(self.now, DT, self.human.xy)
            self.human.tick(self.now, DT, self.robot)

    def tick_until(self, done: Callable[[], bool], limit: int = 400) -> None:
        for _ in range(limit):
            self.tick()
            if done():
                return
        raise AssertionError("condition not reached")


def rng_state(scene: Scene) -> object:
    return scene.human.rng.getstate()


# --- §2 gating ---------------------------------------------------------------------------------


def test_no_evaluation_while_a_reaction_runs() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave")
    scene.tick()
    assert scene.human.decisions == ["wait"] and scene.human.ops
    scene.tick(9)  # the 1 s Wait reaction is still running
    assert scene.human.decisions == ["wait"]
    scene.tick(3)
    assert len(scene.human.decisions) == 2


def test_no_evaluation_while_the_ignore_flag_is_set() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave")
    scene.human.engaged, scene.human.ignore_flag = True, True
    before, xy = rng_state(scene), scene.human.xy
    scene.tick(5)
    assert scene.human.decisions == [] and rng_state(scene) == before
    assert scene.human.xy != xy  # the scripted task went on


@pytest.mark.parametrize("focused, engaged, evaluates", [(False, False, False), (True, False, True),
                                                         (False, True, True), (True, True, True)])
def test_evaluation_needs_robot_focus_or_engagement(focused: bool, engaged: bool, evaluates: bool) -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave", focused=focused)
    scene.human.engaged = engaged
    xy = scene.human.xy
    scene.tick()
    assert bool(scene.human.decisions) is evaluates
    assert (scene.human.xy != xy) is not evaluates  # without a reaction the task advances


@pytest.mark.parametrize("offset_deg, in_vision", [(0, True), (89, True), (-89, True), (91, False), (180, False)])
def test_robot_outside_the_90_degree_cone_disengages_without_flag(offset_deg: float, in_vision: bool) -> None:
    # The robot is at bearing pi from a human at (4, 0); the body is turned offset_deg away from it.
    scene = Scene(fixed_tables("wait"), xy=(4.0, 0.0), yaw=math.pi + math.radians(offset_deg))
    scene.act("wave")
    scene.human.engaged, scene.human.head_focused = True, True
    scene.tick()
    if in_vision:
        assert scene.human.decisions == ["wait"]
    else:
        assert scene.human.decisions == []
        assert not scene.human.engaged and not scene.human.head_focused and not scene.human.ignore_flag


# --- §3 perceived action -----------------------------------------------------------------------


def test_handshake_is_look_outside_the_offer_window_and_handshake_inside() -> None:
    robot = SimRobot(SimConfig(), random.Random(0))
    robot.start_action("handshake", 10.0)
    assert [robot.shown_action(10.0 + t) for t in (0.0, 0.4, 0.5, 1.0, 2.9)] == [
        "look", "look", "handshake", "handshake", "handshake"]
    robot.extend_action_until(14.0)  # the action runs on past the window (after a touch)
    assert robot.shown_action(13.5) == "look"
    robot.finish_action(14.0)
    assert robot.shown_action(14.0) is None  # DoNothing: the human's memory decides


def test_handshake_before_the_window_is_reacted_to_as_look() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("handshake")
    scene.tick()
    assert scene.human.last_reaction == Reaction(1, "look", "wait")


def idle_scene(last_evaluated_at: float, reaction: Reaction | None, wave_ended_at: float = 2.0) -> Scene:
    """The robot ended a wave and idles; the human remembers ``reaction``."""
    scene = Scene(fixed_tables("look"))
    scene.act("wave")
    scene.robot.finish_action(wave_ended_at)
    scene.human.last_evaluated_action_at = last_evaluated_at
    scene.human.last_reaction = reaction
    return scene


def test_between_actions_the_human_perceives_what_it_last_reacted_to_while_its_last_evaluation_is_5_s_old() -> None:
    """Counted from the human's last evaluation during the action (10.0 s), not from the action's
    end (2.0 s, after which the robot's own last action would have been held only until 7.0 s)."""
    scene = idle_scene(10.0, Reaction(1, "wave", "look"))
    human, robot = scene.human, scene.robot
    assert [human.perceived_action(t, robot) for t in (10.0, 12.0, 15.0)] == ["wave"] * 3
    assert [human.perceived_action(t, robot) for t in (15.1, 40.0)] == ["wait", "wait"]
    assert robot.held_action(12.0) == "wait"  # the old rule: 10 s after the wave ended


def test_a_memory_cleared_by_a_task_start_is_perceived_as_no_action_and_ignored() -> None:
    """A task start forgets the last reaction; AvatarBehaviors then looks up DoNothing, finds no
    table row and falls to Ignore, even though the table would say look."""
    scene = idle_scene(9.9, None)
    scene.now = 9.9
    assert scene.human.perceived_action(10.0, scene.robot) is None
    scene.tick()
    assert scene.human.decisions == ["ignore"]
    assert scene.human.last_reaction == Reaction(1, None, "ignore") and scene.human.ignore_flag


@pytest.mark.parametrize(("now", "wave_ended_at", "perceived"), [(7.9, 2.0, "wave"), (8.1, 6.0, "wait")])
def test_the_human_reacts_to_the_remembered_action_then_to_wait(now: float, wave_ended_at: float,
                                                                perceived: str) -> None:
    """A real evaluation during the wave at 3.0 s, then the robot idles: at 7.9 s the human still
    perceives the wave it reacted to, at 8.1 s Wait (the table answers look to both), wherever
    the wave's end lies (the old rule, counting from it, says the opposite in both cases)."""
    scene = idle_scene(3.0, Reaction(1, "wave", "move"), wave_ended_at)
    scene.now = now - DT
    scene.tick()
    assert scene.human.last_reaction == Reaction(1, perceived, "look")


def test_the_5_s_count_from_the_last_evaluation_during_an_action_and_idle_ones_do_not_restart_it() -> None:
    """A look from 0.0 to 1.0 s with one evaluation during it (0.1 s: the table says wait; the
    1 s wait reaction then runs past the look's end). The engaged human re-evaluates after each
    wait, every 1.1 s: it perceives the look it reacted to, repeating its wait without a draw,
    until 5.1 s after that evaluation, then Wait. (The old rule held the look until 6.0 s.)"""
    scene = Scene(fixed_tables("wait"))
    scene.act("look")
    scene.tick()
    scene.robot.finish_action(1.0)
    seen: list[tuple[float, str | None]] = []
    while scene.now < 9.0:
        before = len(scene.human.decisions)
        scene.tick()
        if len(scene.human.decisions) > before:
            seen.append((round(scene.now, 1), scene.human.last_reaction.action))
    assert seen == [(1.2, "look"), (2.3, "look"), (3.4, "look"), (4.5, "look"),
                    (5.6, "wait"), (6.7, "wait"), (7.8, "wait"), (8.9, "wait")]
    assert scene.human.last_evaluated_action_at == pytest.approx(0.1)


@pytest.mark.parametrize(("action", "held"), [("wave", "wave"), ("look", "look"), ("wait", "wait"),
                                              ("handshake", "look")])
def test_the_old_rule_holds_the_robots_last_action_5_s_after_its_end(action: str, held: str) -> None:
    """``idle_action_rule: robot_last``, kept so runs from before the fix can be reproduced."""
    robot = SimRobot(SimConfig(), random.Random(0))
    assert robot.held_action(0.0) == "wait"  # before any action
    robot.start_action(action, 0.0)
    robot.finish_action(3.0)
    assert [robot.held_action(t) for t in (3.0, 5.0, 7.9)] == [held] * 3
    assert [robot.held_action(t) for t in (8.1, 30.0)] == ["wait", "wait"]
    human = SimHuman(SimConfig(idle_action_rule="robot_last"), fixed_tables("look"), random.Random(1))
    human.last_evaluated_action_at = 7.0  # what the new rule would count from
    assert (human.perceived_action(5.0, robot), human.perceived_action(9.0, robot)) == (held, "wait")
    with pytest.raises(ValueError, match=r"idle_action_rule must be one of \('reacted', 'robot_last'\)"):
        SimConfig(idle_action_rule="never")


# --- §4 decision procedure ---------------------------------------------------------------------


def test_same_step_after_an_ignore_is_ignore_without_draw() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave")
    scene.human.last_reaction = Reaction(scene.robot.step, "look", "ignore")
    before = rng_state(scene)
    scene.tick()
    assert scene.human.decisions == ["ignore"] and scene.human.ignore_flag
    assert rng_state(scene) == before


@pytest.mark.parametrize("previous", ["wait", "look"])
def test_repeated_wait_or_look_in_the_same_step_does_not_draw(previous: str) -> None:
    scene = Scene(fixed_tables("move"))
    scene.act("wave")
    scene.human.engaged = True
    scene.human.last_reaction = Reaction(scene.robot.step, "wave", previous)
    before = rng_state(scene)
    scene.tick()
    assert scene.human.decisions == [previous] and rng_state(scene) == before
    assert scene.human.stagnation_start == pytest.approx(scene.now)  # started at the first repetition


def test_repeated_action_in_a_later_step_draws() -> None:
    scene = Scene(fixed_tables("move"))
    scene.act("wave")
    scene.human.engaged = True
    scene.human.last_reaction = Reaction(scene.robot.step - 1, "wave", "wait")
    before = rng_state(scene)
    scene.tick()
    assert scene.human.decisions == ["move"] and rng_state(scene) != before


@pytest.mark.parametrize("step_offset", [0, -1])
def test_repetition_after_a_handshake_is_ignore(step_offset: int) -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("look")
    scene.human.engaged = True
    scene.human.last_reaction = Reaction(scene.robot.step + step_offset, "look", "handshake")
    before = rng_state(scene)
    scene.tick()
    assert scene.human.decisions == ["ignore"] and scene.human.ignore_flag
    assert rng_state(scene) == before


@pytest.mark.parametrize("elapsed_s, decision", [(9.5, "wait"), (10.5, "ignore")])
def test_ten_seconds_of_repetition_is_ignore(elapsed_s: float, decision: str) -> None:
    scene = Scene(fixed_tables("look"))
    scene.act("wave")
    scene.now = 20.0
    scene.human.engaged = True
    scene.human.last_reaction = Reaction(scene.robot.step, "wave", "wait")
    scene.human.stagnation_start = scene.now + DT - elapsed_s
    scene.tick()
    assert scene.human.decisions == [decision]
    assert scene.human.ignore_flag is (decision == "ignore")


def test_repeated_wait_reactions_end_in_boredom_after_10_s() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave")
    times: list[float] = []
    after_first_draw = None
    while "ignore" not in scene.human.decisions and scene.now < 20.0:
        scene.tick()
        if len(scene.human.decisions) > len(times):
            times.append(scene.now)
            after_first_draw = after_first_draw or rng_state(scene)
    decisions = scene.human.decisions
    assert decisions[-1] == "ignore" and set(decisions[:-1]) == {"wait"} and len(decisions) > 5
    assert rng_state(scene) == after_first_draw  # only the first decision drew
    start = scene.human.stagnation_start
    assert start == pytest.approx(times[1])
    assert times[-1] - start >= 10.0 - 1e-6 and times[-2] - start < 10.0


def test_a_different_action_resets_the_stagnation_timer_and_draws() -> None:
    scene = Scene(fixed_tables("move"))
    scene.act("look")
    scene.human.engaged = True
    scene.human.last_reaction = Reaction(scene.robot.step, "wave", "wait")
    scene.human.stagnation_start = 0.0
    before = rng_state(scene)
    scene.tick()
    assert scene.human.decisions == ["move"] and rng_state(scene) != before
    assert scene.human.stagnation_start is None


# --- §5 reactions ------------------------------------------------------------------------------


def test_move_walks_to_the_robot_marker_and_faces_the_robot() -> None:
    start = (4.0, 2.0)
    scene = Scene(fixed_tables("move"), xy=start, yaw=bearing_to(start, (0.0, 0.0)))
    robot, human = scene.robot, scene.human
    marker = WAYPOINTS["Robot"]
    assert marker == pytest.approx((robot.xy[0] + math.cos(robot.yaw), robot.xy[1] + math.sin(robot.yaw)))
    scene.act("wave")
    scene.tick()
    assert human.decisions == ["move"]
    began = scene.now
    scene.tick_until(lambda: not human.ops)
    assert distance(human.xy, marker) <= scene.config.reach_tolerance_m + 1e-9
    assert abs(wrap_angle(human.yaw - bearing_to(human.xy, robot.xy))) < 1e-9
    assert human.head_focused and human.faces(robot) and human.distance_band(robot) == "close"
    walk_s = (distance(start, marker) - scene.config.reach_tolerance_m) / scene.config.walk_speed_mps
    assert scene.now - began == pytest.approx(1.0 + walk_s + 0.3 + 1.0, abs=0.25)


@pytest.mark.parametrize("now, xy, touch", [(1.0, (1.5, 0.0), True), (2.9, (8.0, 0.0), True),
                                            (0.2, (1.5, 0.0), False)],
                         ids=["window-close", "window-far-no-distance-check", "before-window"])
def test_handshake_touches_only_while_the_offer_window_is_open(
        now: float, xy: tuple[float, float], touch: bool) -> None:
    scene = Scene(fixed_tables("handshake"), xy=xy)
    scene.act("handshake")
    scene.now = now - DT
    scene.tick()
    human = scene.human
    assert human.decisions == ["handshake"] and human.hand_touch is touch
    if touch:
        assert scene.robot.action_end >= now + scene.config.handshake_close_s - 1e-9
        scene.tick_until(lambda: not human.ops)
        assert not human.engaged and not human.head_focused
    else:  # only a glance, which the repetition rule turns into Ignore
        assert human.head_focused and not human.ops
        scene.tick()
        assert human.decisions == ["handshake", "ignore"] and human.ignore_flag and not human.hand_touch


def test_ignore_latch_holds_until_the_second_task_command() -> None:
    route = (TaskCommand("wait", seconds=2.0), TaskCommand("wait", seconds=1.0), TaskCommand("wait", seconds=5.0))
    scene = Scene(fixed_tables("ignore"), route=route)
    scene.act("wave", focused=False)
    scene.tick(5)  # task 0 is half a second in
    assert scene.human.decisions == [] and scene.human.task_index == 0
    scene.robot.focused = True
    scene.tick()
    human, ignored_at = scene.human, scene.now
    assert human.decisions == ["ignore"] and human.ignore_flag and not human.head_focused
    human.tables = fixed_tables("wait")
    trace: list[tuple[float, int, int]] = []
    while len(human.decisions) < 2 and scene.now < 10.0:
        scene.tick()
        trace.append((scene.now, human.task_index, len(human.decisions)))
    assert len(human.decisions) == 2 and not human.ignore_flag
    assert all(n == 1 for _, index, n in trace if index == 0)  # no evaluation during the first command
    assert trace[-1][1] == 1  # evaluation resumed during the second command
    reached_task_1 = min(t for t, index, _ in trace if index == 1)
    assert reached_task_1 >= ignored_at + 2.0 - 0.05  # the cancelled command reran from its start


def test_starting_a_task_forgets_the_last_reaction() -> None:
    scene = Scene(fixed_tables("wait"))
    scene.act("wave", focused=False)
    scene.human.last_reaction = Reaction(scene.robot.step, "wave", "wait")
    scene.tick()
    assert scene.human.decisions == [] and scene.human.last_reaction is None


# --- §6 face label and events ------------------------------------------------------------------


def placed_env(xy: tuple[float, float], yaw: float, group: str = "positive",
               tables: ReactionTables | None = None, rewards: RewardTable | None = None) -> SocialEnv:
    """An env after reset, with the human placed by hand in a fresh state and the robot head centred."""
    env = SocialEnv(SimConfig(emotion_override=group), rewards)
    env.reset(seed=0)
    if tables is not None:
        env.human.tables = tables
    env.human.reset(xy, yaw, group)
    env.robot.head_yaw = env.robot.head_target = 0.0
    return env


@pytest.mark.parametrize("offset_deg, visible", [(0, True), (60, True), (80, True), (-80, True),
                                                 (83, False), (120, False), (180, False)])
def test_face_label_needs_the_face_turned_to_the_robot(offset_deg: float, visible: bool) -> None:
    # cos(81.4 deg) = 0.15
    env = placed_env((4.0, 0.0), math.pi + math.radians(offset_deg))
    assert env.face_label() == ("enjoyment" if visible else NO_FACE)


@pytest.mark.parametrize("xy, offset_deg, visible", [((4.0, 0.0), 85, True), ((4.0, 0.0), 95, False),
                                                     ((11.0, 0.0), 85, False)],
                         ids=["ik-turns-head", "ik-beyond-90-deg", "ik-beyond-10-m"])
def test_head_ik_counts_for_facing(xy: tuple[float, float], offset_deg: float, visible: bool) -> None:
    env = placed_env(xy, math.pi + math.radians(offset_deg))
    assert env.face_label() == NO_FACE
    env.human.head_focused = True
    assert env.face_label() == ("enjoyment" if visible else NO_FACE)


def test_face_label_needs_the_camera_frustum() -> None:
    xy = (4.0 * math.cos(math.radians(40)), 4.0 * math.sin(math.radians(40)))
    env = placed_env(xy, bearing_to(xy, (0.0, 0.0)))
    assert env.face_label() == NO_FACE  # 40 deg off a 56.3 deg field of view
    env.robot.head_yaw = math.radians(22)
    assert env.face_label() == "enjoyment"


@pytest.mark.parametrize("d, visible", [(11.5, True), (12.5, False)])
def test_face_label_needs_less_than_12_m(d: float, visible: bool) -> None:
    env = placed_env((d, 0.0), math.pi)
    assert env.face_label() == ("enjoyment" if visible else NO_FACE)


@pytest.mark.parametrize("group, label", [("neutral", "neutral"), ("positive", "enjoyment"),
                                          ("negative", "sadness")])
def test_face_label_shows_the_group_expression(group: str, label: str) -> None:
    assert GROUP_TO_EKMAN[group] == label
    assert placed_env((3.0, 0.0), math.pi, group=group).face_label() == label


REWARDS = RewardTable(hs_success=1.0, hs_fail=-0.2, eg_success=0.5, eg_fail=-0.1, neutral=0.0, ep_fail=-1.0)


@pytest.mark.parametrize(
    "xy, decision, engaged, gaze",
    [((1.5, 0.0), "wait", False, True), ((1.5, 0.0), "ignore", False, False),
     ((3.0, 2.0), "wait", True, False)],
    ids=["focused-and-wait-reaction", "focused-but-ignored", "engaged-but-outside-22-deg"],
)
def test_eye_gaze_is_engagement_and_robot_focus_in_the_action_window(
        xy: tuple[float, float], decision: str, engaged: bool, gaze: bool) -> None:
    env = placed_env(xy, bearing_to(xy, (0.0, 0.0)), tables=fixed_tables(decision), rewards=REWARDS)
    env.human.engaged = engaged
    _, reward, _, _, info = env.step(2)  # wave
    assert info["eye_gaze"] is gaze
    assert reward == action_reward(REWARDS, "wave", False, gaze) == (0.5 if gaze else -0.1)


def test_eye_gaze_is_not_counted_during_the_capture() -> None:
    env = placed_env((1.5, 0.0), math.pi, tables=fixed_tables("wait"), rewards=REWARDS)
    _, reward, _, _, info = env.step(0)  # robot Wait: nobody is focused during the action
    assert not info["eye_gaze"] and reward == REWARDS.neutral


@pytest.mark.parametrize("action, touch", [(3, True), (1, False)], ids=["handshake", "look"])
def test_hand_touch_only_from_a_handshake_in_the_offer_window(action: int, touch: bool) -> None:
    # Look rows -> Wait, HS rows -> Handshake: the human waits, then takes the offered hand.
    env = placed_env((1.5, 0.0), math.pi, tables=fixed_tables("handshake", look="wait"), rewards=REWARDS)
    if action == 1:
        env.human.tables = fixed_tables("handshake")  # a Handshake drawn to a Look: only a glance
    _, reward, terminated, _, info = env.step(action)
    assert "handshake" in env.human.decisions
    assert info["hand_touch"] is touch and terminated is touch
    assert reward == (REWARDS.hs_success if touch else REWARDS.neutral)


# --- §8 robot focus ----------------------------------------------------------------------------


def human_at_bearing(deg: float, d: float = 4.0) -> tuple[float, float]:
    return d * math.cos(math.radians(deg)), d * math.sin(math.radians(deg))


@pytest.mark.parametrize("action", ["look", "wave", "handshake"])
@pytest.mark.parametrize("deg, focused", [(0, True), (15, True), (-21, True), (23, False), (-30, False),
                                          (60, False)])
def test_robot_focuses_only_within_22_degrees_of_the_neutral_pose(action: str, deg: float, focused: bool) -> None:
    robot = SimRobot(SimConfig(), random.Random(0))
    robot.start_action(action, 0.0)
    for k in range(1, 6):
        robot.tick(k * DT, DT, human_at_bearing(deg))
    assert robot.focused is focused


def test_a_lost_person_clears_the_focus_but_the_capture_keeps_it() -> None:
    robot = SimRobot(SimConfig(), random.Random(0))
    robot.start_action("look", 0.0)
    robot.tick(0.1, DT, human_at_bearing(10))
    assert robot.focused and robot.head_target == pytest.approx(math.radians(10))
    robot.tick(0.2, DT, human_at_bearing(30))
    assert not robot.focused
    robot.tick(0.3, DT, human_at_bearing(5))
    robot.finish_action(3.0)  # the capture (DoNothing) keeps the focus
    robot.tick(3.1, DT, human_at_bearing(40))
    assert robot.focused


def test_focus_is_cleared_at_each_new_action_and_wait_focuses_nobody() -> None:
    robot = SimRobot(SimConfig(), random.Random(0))
    robot.start_action("look", 0.0)
    robot.tick(0.1, DT, human_at_bearing(0))
    assert robot.focused
    robot.start_action("wave", 3.0)
    assert not robot.focused
    robot.tick(3.1, DT, human_at_bearing(0))
    assert robot.focused
    robot.start_action("wait", 6.0)
    assert not robot.focused
    targets = set()
    for k in range(1, 301):  # 30 s of Wait: a new random neck yaw every 5 s, nobody focused
        robot.tick(6.0 + k * DT, DT, human_at_bearing(0))
        assert not robot.focused
        targets.add(round(math.degrees(robot.head_target), 6))
    assert all(t == int(t) and -22 <= t < 22 for t in targets) and len(targets) > 1
