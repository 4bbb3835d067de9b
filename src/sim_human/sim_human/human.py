"""The simulated human (SimDRLSR ``AvatarBehaviors.cs``): scripted tasks plus table-driven reactions.

Every rule cites ``docs/human-model.md`` by section. Per tick, a running reaction advances; otherwise the
human evaluates a reaction (gating §2, decision §4) and only if none is queued does its task advance.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from sim_human.config import SimConfig
from sim_human.robot import SimRobot
from sim_human.tables import ReactionTables
from sim_human.world import (
    DEFAULT_ROUTE,
    ROBOT_MARKER,
    TaskCommand,
    bearing_to,
    distance,
    robot_marker,
    room,
    wrap_angle,
)


@dataclass(frozen=True)
class Reaction:
    """The last decision: the robot step it reacted to, the perceived action and the decision."""

    step: int
    action: str | None  # None: the robot idled and the memory of the last reaction had been cleared
    decision: str


@dataclass
class Op:
    """One primitive of a reaction: focus, reset_head, wait, walk, turn, touch, disengage."""

    kind: str
    seconds: float = 0.0
    target: tuple[float, float] = (0.0, 0.0)


class SimHuman:
    def __init__(
        self,
        config: SimConfig,
        tables: ReactionTables,
        rng: random.Random,
        route: tuple[TaskCommand, ...] = DEFAULT_ROUTE,
    ) -> None:
        self.config = config
        self.tables = tables
        self.rng = rng
        self.route = route
        self.room = room(config.room_scale)
        self.vision_half_angle = math.radians(config.human_vision_angle_deg)
        self.head_ik_angle = math.radians(config.head_ik_max_angle_deg)
        self.reset((5.0, 0.0), 0.0, "neutral")

    def reset(self, xy: tuple[float, float], yaw: float, group: str) -> None:
        self.xy = xy
        self.yaw = yaw
        self.group = group
        self.engaged = False
        self.ignore_flag = False
        self._task_starts_since_ignore = 0
        self.last_reaction: Reaction | None = None
        self.last_evaluated_action_at = -math.inf  # the last evaluation while the robot ran an action
        self.stagnation_start: float | None = None
        self.head_focused = False
        self.ops: list[Op] = []
        self._op_elapsed = 0.0
        self.task_index = 0
        self._task_running = False
        self._task_elapsed = 0.0
        self.decisions: list[str] = []  # every decision taken, for tests and logs
        self.hand_touch = False  # set when a touch happens; the env clears it per action

    # --- geometry ---
    def head_forward(self, robot: SimRobot) -> float:
        """Head direction: towards the robot while focused (head IK limits), else the body's heading."""
        if self.head_focused:
            to_robot = bearing_to(self.xy, robot.xy)
            if (
                abs(wrap_angle(to_robot - self.yaw)) < self.head_ik_angle
                and distance(self.xy, robot.xy) < self.config.head_ik_max_distance_m
            ):
                return to_robot
        return self.yaw

    def robot_in_vision(self, robot: SimRobot) -> bool:
        return abs(wrap_angle(bearing_to(self.xy, robot.xy) - self.yaw)) <= self.vision_half_angle

    def distance_band(self, robot: SimRobot) -> str:
        d = distance(self.xy, robot.xy)
        if d <= self.config.close_distance_m:
            return "close"
        return "middle" if d <= self.config.far_distance_m else "far"

    def faces(self, robot: SimRobot) -> bool:
        """§6 facing rule: dot(normalize(robot - head), head forward) >= 0.15 (head IK counts)."""
        angle = wrap_angle(bearing_to(self.xy, robot.xy) - self.head_forward(robot))
        return math.cos(angle) >= self.config.facing_dot_threshold

    # --- the tick ---
    def tick(self, now: float, dt: float, robot: SimRobot) -> None:
        if self.ops:
            self._advance_reaction(dt, robot)
            return
        # the first gates of §2 here, not in _evaluate: most ticks stop at them, and a call costs more
        if not self.ignore_flag and (robot.focused or self.engaged) and self._evaluate(now, robot):
            return
        self._advance_task(dt, robot)

    def _evaluate(self, now: float, robot: SimRobot) -> bool:
        """The rest of the gating (§2; :meth:`tick` checks the ignore latch and that either side is
        engaged) then the decision (§4). Returns True when a reaction was queued."""
        if not self.robot_in_vision(robot):
            self.engaged = False
            self.head_focused = False
            return False
        perceived = self.perceived_action(now, robot)
        if robot.action is not None:
            self.last_evaluated_action_at = now
        decision = self._decide(now, perceived, robot)
        self._start_reaction(decision, robot, now)
        return True

    def perceived_action(self, now: float, robot: SimRobot) -> str | None:
        """§3: the robot's action as shown; between actions (DoNothing) the action this human last
        reacted to, if it last evaluated during a robot action at most ``perceived_action_hold_s``
        ago, else Wait. None when that memory was cleared by a task start (``_start_task``): the
        source then finds no table row and ignores (:meth:`_draw`)."""
        shown = robot.shown_action(now)
        if shown is not None:
            return shown
        if self.config.idle_action_rule == "robot_last":
            return robot.held_action(now)
        if now - self.last_evaluated_action_at > self.config.perceived_action_hold_s:
            return "wait"
        return None if self.last_reaction is None else self.last_reaction.action

    def table_mode(self, robot: SimRobot) -> str:
        if not self.engaged:
            return "human_notengd"
        return "engaged" if robot.focused else "robot_notengd"

    def _decide(self, now: float, perceived: str | None, robot: SimRobot) -> str:
        last, step = self.last_reaction, robot.step
        if last is not None and last.step == step and last.decision == "ignore":
            decision = self._ignore()
        elif last is not None and last.action == perceived:
            if self.stagnation_start is None:
                self.stagnation_start = now
            if now - self.stagnation_start < self.config.tolerance_s:
                if last.decision in ("wait", "look") and last.step == step:
                    decision = last.decision
                elif last.decision == "handshake":
                    decision = self._ignore()
                else:
                    decision = self._draw(perceived, robot)
            else:
                decision = self._ignore()  # bored by repetition
        else:
            self.stagnation_start = None
            decision = self._draw(perceived, robot)
        self.last_reaction = Reaction(step, perceived, decision)
        self.engaged = decision != "ignore"
        self.decisions.append(decision)
        return decision

    def _draw(self, perceived: str | None, robot: SimRobot) -> str:
        if perceived is None:  # no robot action to look up: AvatarBehaviors' switch falls to its default, Ignore
            return self._ignore()
        decision = self.tables.draw(self.group, self.table_mode(robot), perceived, self.distance_band(robot), self.rng)
        if decision == "ignore":
            self._ignore()
        return decision

    def _ignore(self) -> str:
        self.ignore_flag = True
        self._task_starts_since_ignore = 0
        return "ignore"

    # --- reactions (§5) ---
    def _start_reaction(self, decision: str, robot: SimRobot, now: float) -> None:
        self._task_running = False  # cancels the running task command; it reruns later
        wait = self.config.reaction_wait_s
        if decision == "ignore":
            ops = [Op("reset_head")]
        elif decision == "wait":
            ops = [Op("wait", wait)]
        elif decision == "look":
            ops = [Op("focus"), Op("wait", wait)]
        elif decision == "move":
            ops = [Op("focus"), Op("wait", wait), Op("walk", target=robot_marker(robot.xy, robot.yaw)), Op("wait", 0.3),
                   Op("turn"), Op("wait", wait)]
        elif robot.offer_window_open(now):  # handshake, with the hand offered: the success event
            ops = [Op("focus"), Op("touch"), Op("wait", 0.5), Op("wait", 0.5), Op("reset_head"), Op("disengage")]
            robot.extend_action_until(now + self.config.handshake_close_s)
        else:  # handshake drawn with no hand offered: only a glance
            ops = [Op("focus")]
        self.ops = ops
        self._op_elapsed = 0.0
        self._advance_reaction(0.0, robot)

    def _advance_reaction(self, dt: float, robot: SimRobot) -> None:
        """Run instant ops at once and spend ``dt`` on the first timed op."""
        while self.ops:
            op = self.ops[0]
            if op.kind == "wait":
                self._op_elapsed += dt
                dt = 0.0
                if self._op_elapsed + 1e-9 < op.seconds:
                    return
            elif op.kind == "walk":
                if not self._walk_towards(op.target, dt):
                    return
                dt = 0.0
            elif op.kind == "focus":
                self.head_focused = True
            elif op.kind == "reset_head":
                self.head_focused = False
            elif op.kind == "turn":
                self.yaw = bearing_to(self.xy, robot.xy)
            elif op.kind == "touch":
                self.hand_touch = True
            elif op.kind == "disengage":
                self.engaged = False
            self.ops.pop(0)
            self._op_elapsed = 0.0

    def _walk_towards(self, target: tuple[float, float], dt: float) -> bool:
        """Walk straight at walking speed; True once within the reach tolerance. ``distance`` and
        ``bearing_to`` are written out (the same arithmetic): this runs on most of ~110 ticks per step."""
        (x, y), (target_x, target_y) = self.xy, target
        gap, tolerance = math.hypot(x - target_x, y - target_y), self.config.reach_tolerance_m
        if gap <= tolerance:
            return True
        self.yaw = yaw = math.atan2(target_y - y, target_x - x)
        step = min(gap, self.config.walk_speed_mps * dt)
        x, y = x + step * math.cos(yaw), y + step * math.sin(yaw)
        self.xy = (x, y)
        return math.hypot(x - target_x, y - target_y) <= tolerance

    # --- tasks (§1) ---
    def _advance_task(self, dt: float, robot: SimRobot) -> None:
        command = self.route[self.task_index]
        if not self._task_running:
            self._start_task()
        if command.kind == "walk":
            if command.waypoint == ROBOT_MARKER:
                target = robot_marker(robot.xy, robot.yaw)
            else:
                target = self.room.waypoints[command.waypoint]
            done = self._walk_towards(target, dt)
        else:
            self._task_elapsed += dt
            done = self._task_elapsed + 1e-9 >= command.seconds
        if done:
            self.task_index = (self.task_index + 1) % len(self.route)
            self._task_running = False

    def _start_task(self) -> None:
        """(Re)starting a task command forgets the last reaction and counts towards the ignore latch."""
        self._task_running = True
        self._task_elapsed = 0.0
        self.last_reaction = None
        if self.ignore_flag:
            self._task_starts_since_ignore += 1
            if self._task_starts_since_ignore >= 2:  # evaluation resumes with the second task command
                self.ignore_flag = False
