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
    ROBOT_PLACEMENTS,
    ROBOT_XY,
    ROBOT_YAW,
    ROBOT_YAW_JITTER,
    SPAWN_POINTS,
    bearing_to,
    distance,
    wrap_angle,
)
from test_human_rules import fixed_tables


def world_draws(seed: int, placement: bool) -> tuple:
    """The env stream's state after an episode's draws, made by hand: placement (random only), group,
    spawn point, heading (towards / away / sideways) and its jitter."""
    rng = random.Random(seed)
    if placement:
        rng.choice(ROBOT_PLACEMENTS)
        rng.uniform(-ROBOT_YAW_JITTER, ROBOT_YAW_JITTER)
    rng.choice(EMOTION_GROUPS)
    rng.choice(SPAWN_POINTS)
    rng.choice((0.0, math.pi, math.pi / 2, -math.pi / 2))
    rng.uniform(-0.4, 0.4)
    return rng.getstate()


@pytest.mark.parametrize("placement", ["fixed", "random"])
def test_an_episode_draws_its_placement_first_and_a_fixed_robot_draws_nothing(placement: str) -> None:
    """So the fixed world's episodes are those of every run before placements existed."""
    env = SocialEnv(SimConfig(robot_placement=placement))
    for seed in range(5):
        env.reset(seed=seed)
        assert env.rng.getstate() == world_draws(seed, placement == "random")
        if placement == "fixed":
            assert (env.robot.xy, env.robot.yaw) == (ROBOT_XY, ROBOT_YAW)


def test_a_random_placement_is_one_of_the_rooms_with_its_heading_jitter() -> None:
    env = SocialEnv(SimConfig(robot_placement="random"))
    seen = set()
    for seed in range(40):
        env.reset(seed=seed)
        (x, y), yaw = env.robot.xy, env.robot.yaw
        index = next(i for i, p in enumerate(ROBOT_PLACEMENTS) if (p[0], p[1]) == (x, y))
        assert abs(wrap_angle(yaw - ROBOT_PLACEMENTS[index][2])) <= ROBOT_YAW_JITTER + 1e-12
        assert env.robot.head_yaw == 0.0 and distance(env.human.xy, env.robot.xy) > 1.0
        seen.add(index)
    assert seen == set(range(len(ROBOT_PLACEMENTS)))
    with pytest.raises(ValueError, match=r"robot_placement must be one of \('fixed', 'random'\)"):
        SimConfig(robot_placement="anywhere")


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
