"""``robot_placement``: the robot at the hall's end every episode (fixed), or at one of the room's
placements with a heading jitter (random), the ``Robot`` marker following it."""

from __future__ import annotations

import math
import random

import pytest
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.human import SimHuman
from sim_human.robot import SimRobot
from sim_human.tables import EMOTION_GROUPS
from sim_human.world import (
    ROBOT_MARKER,
    ROBOT_PLACEMENTS,
    ROBOT_XY,
    ROBOT_YAW,
    ROBOT_YAW_JITTER,
    SPAWN_POINTS,
    bearing_to,
    distance,
    room,
    wrap_angle,
)
from test_human_rules import fixed_tables


def world_draws(seed: int, placement: bool, scale: float) -> tuple:
    """The env stream's state after an episode's draws, made by hand: placement (random only), group,
    spawn point, heading (towards / away / sideways) and its jitter."""
    rng = random.Random(seed)
    if placement:
        rng.choice(room(scale).robot_placements)
        rng.uniform(-ROBOT_YAW_JITTER, ROBOT_YAW_JITTER)
    rng.choice(EMOTION_GROUPS)
    rng.choice(room(scale).spawn_points)
    rng.choice((0.0, math.pi, math.pi / 2, -math.pi / 2))
    rng.uniform(-0.4, 0.4)
    return rng.getstate()


@pytest.mark.parametrize("placement", ["fixed", "random"])
def test_an_episode_draws_its_placement_first_and_a_fixed_robot_draws_nothing(placement: str) -> None:
    """So the fixed world's episodes are those of every run before placements existed."""
    env = SocialEnv(SimConfig(robot_placement=placement))
    for seed in range(5):
        env.reset(seed=seed)
        assert env.rng.getstate() == world_draws(seed, placement == "random", env.config.room_scale)
        if placement == "fixed":
            assert (env.robot.xy, env.robot.yaw) == (ROBOT_XY, ROBOT_YAW)


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_a_random_placement_is_one_of_the_rooms_with_its_heading_jitter(scale: float) -> None:
    env = SocialEnv(SimConfig(robot_placement="random", room_scale=scale))
    places = [(x * scale, y * scale, yaw) for x, y, yaw in ROBOT_PLACEMENTS]  # the hall's, scaled about the origin
    seen = set()
    for seed in range(40):
        env.reset(seed=seed)
        (x, y), yaw = env.robot.xy, env.robot.yaw
        index = next(i for i, p in enumerate(places) if (p[0], p[1]) == (x, y))
        assert abs(wrap_angle(yaw - places[index][2])) <= ROBOT_YAW_JITTER + 1e-12
        assert env.robot.head_yaw == 0.0 and distance(env.human.xy, env.robot.xy) > 0.5
        seen.add(index)
    assert seen == set(range(len(ROBOT_PLACEMENTS)))
    with pytest.raises(ValueError, match=r"robot_placement must be one of \('fixed', 'random'\)"):
        SimConfig(robot_placement="anywhere")


def test_the_room_scales_about_the_robot_and_the_marker_stays_1_m_in_front() -> None:
    half = room(0.5)
    assert half.waypoints["Exit1"] == (7.5, -2.5) and half.spawn_points[0] == (0.8, 0.35)  # (15, -5), (1.6, 0.7)
    assert ROBOT_MARKER not in half.waypoints  # robot_marker() places it
    assert room(1.0).spawn_points == SPAWN_POINTS
    with pytest.raises(ValueError, match=r"room_scale must be in \[0.2, 2.0\]"):
        SimConfig(room_scale=0.1)


def test_the_move_reaction_walks_to_1_m_in_front_of_a_placed_robot() -> None:
    """A robot on the right-hand wall at (5, -5.5), facing +y: its marker is (5, -4.5)."""
    config = SimConfig()
    robot = SimRobot(config, random.Random(0))
    robot.place((5.0, -5.5), math.pi / 2)
    human = SimHuman(config, fixed_tables("move"), random.Random(1))
    start = (6.0, -1.0)
    human.reset(start, bearing_to(start, robot.xy), "neutral")
    robot.start_action("wave", 0.0)
    robot.focused = True
    now = 0.0
    while (not human.decisions or human.ops) and now < 30.0:
        now += 0.1
        human.tick(now, 0.1, robot)
    assert human.decisions[0] == "move"
    assert distance(human.xy, (5.0, -4.5)) <= config.reach_tolerance_m + 1e-9
    assert human.distance_band(robot) == "close" and human.faces(robot)


def test_a_robot_turned_away_no_longer_sees_a_person_standing_where_it_saw_them() -> None:
    """The robot keeps the person's bearing while nothing moved; turning the robot must drop it. A person
    standing at (3, 0.5) is at atan2(0.5, 3) = 9.5 deg, inside Look's +-22 deg; with the robot turned to
    face +y (by ``place``, or by its yaw alone) the same tuple is at 9.5 - 90 = -80.5 deg: not seen."""
    robot = SimRobot(SimConfig(), random.Random(0))
    person = (3.0, 0.5)
    robot.start_action("look", 0.0)
    robot.tick(0.1, 0.1, person)
    assert robot.focused and robot.head_target == pytest.approx(math.atan2(0.5, 3.0))
    robot.place((0.0, 0.0), math.pi / 2)
    robot.reset()
    robot.start_action("look", 0.2)
    robot.tick(0.3, 0.1, person)
    assert not robot.focused
    robot.place((0.0, 0.0), 0.0)
    robot.reset()
    robot.start_action("look", 0.4)
    robot.tick(0.5, 0.1, person)
    assert robot.focused
    robot.yaw = math.pi / 2  # turned without place(): the same answer
    robot.tick(0.6, 0.1, person)
    assert not robot.focused
