"""The simulated robot body (SimDRLSR ``RobotInteraction.cs``): head yaw, focus and action timing."""

from __future__ import annotations

import math
import random

from socialdqn_common.actions import ACTIONS

from sim_human.config import SimConfig
from sim_human.world import ROBOT_XY, ROBOT_YAW


class SimRobot:
    """Executes one action at a time; ``action is None`` is SimDRLSR's DoNothing (between actions)."""

    def __init__(self, config: SimConfig, rng: random.Random) -> None:
        self.config = config
        self.rng = rng
        self.xy = ROBOT_XY
        self.yaw = ROBOT_YAW
        self.focus_limit = math.radians(config.robot_focus_yaw_deg)
        self.search_half_angle = math.radians(config.camera_hfov_deg + config.search_offset_h_deg) / 2
        self._alpha_dt, self._alpha = math.nan, math.nan
        self._bearing_key: tuple = (None, None, math.nan)  # person's xy, robot's xy, robot's yaw
        self._bearing = math.nan
        self.reset()

    def place(self, xy: tuple[float, float], yaw: float) -> None:
        """Stand somewhere else in the room (``robot_placement: random``); call :meth:`reset` after."""
        self.xy, self.yaw = xy, yaw

    def reset(self) -> None:
        self.head_yaw = 0.0  # relative to the body, radians
        self.head_target = 0.0
        self.focused = False
        self.action: str | None = None
        self.action_start = 0.0
        self.action_end = 0.0
        self.last_action: str | None = None
        self.last_action_end = -math.inf
        self.step = 0
        self._next_wait_look = 0.0

    # --- actions ---
    def start_action(self, action: str, now: float) -> None:
        if action not in ACTIONS:
            raise ValueError(f"unknown robot action {action!r}")
        self.step += 1
        self.action = action
        self.action_start = now
        self.action_end = now + self.config.action_min_duration_s
        self.focused = False  # focus is cleared at each new robot action
        self._next_wait_look = now

    def extend_action_until(self, end: float) -> None:
        """Keep the action running (the handshake's closing motion after a touch)."""
        self.action_end = max(self.action_end, end)

    def finish_action(self, now: float) -> None:
        self.last_action = self.action
        self.last_action_end = now
        self.action = None

    def offer_window_open(self, now: float) -> bool:
        """The "Try Handshake" animator state: the hand is offered."""
        if self.action != "handshake":
            return False
        start, end = self.config.offer_window_s
        return start <= now - self.action_start < end

    def shown_action(self, now: float) -> str | None:
        """The running action as a human sees it (HandShake is Look outside the "Try Handshake" window);
        None between actions (DoNothing), where the human's own memory decides (``SimHuman.perceived_action``)."""
        if self.action == "handshake" and not self.offer_window_open(now):
            return "look"
        return self.action

    def held_action(self, now: float) -> str:
        """The rule before 2026-12-16 (``idle_action_rule: robot_last``): between actions, the robot's own
        last action for ``perceived_action_hold_s`` after it ended (HandShake as Look), then Wait."""
        if self.last_action is not None and now - self.last_action_end < self.config.perceived_action_hold_s:
            return "look" if self.last_action == "handshake" else self.last_action
        return "wait"

    # --- per-tick update ---
    def _sees(self, bearing: float) -> bool:
        """Look's visibility test for a person at ``bearing`` from the body's heading: within +-22 deg of
        the neutral pose and the search cone of the head."""
        return abs(bearing) <= self.focus_limit and abs(bearing - self.head_yaw) <= self.search_half_angle

    def tick(self, now: float, dt: float, human_xy: tuple[float, float]) -> None:
        if self.action == "wait":
            if now >= self._next_wait_look:
                # every 5 s an integer neck yaw in [-22, 22) degrees
                self.head_target = math.radians(self.rng.randrange(-22, 22))
                self._next_wait_look = now + self.config.wait_look_period_s
        elif self.action is not None:  # look, wave and handshake all track the nearest visible person
            self.focused = self._sees(self._bearing_of(human_xy))
        if self.focused:  # tracking continues through the capture, where the focus is kept
            self.head_target = max(-self.focus_limit, min(self.focus_limit, self._bearing_of(human_xy)))
        self.head_yaw += (self.head_target - self.head_yaw) * self._neck_alpha(dt)

    def _bearing_of(self, human_xy: tuple[float, float]) -> float:
        """The person's bearing from the body's heading, ``wrap_angle(bearing_to(...) - yaw)`` written out,
        kept while neither the person's position nor the robot's pose changed (the same tuples, the same
        yaw: a standing person, a second use in a tick): the simulator's hottest loop runs ~110 ticks a step."""
        person, robot, yaw = self._bearing_key
        if human_xy is not person or self.xy is not robot or self.yaw != yaw:
            angle = math.atan2(human_xy[1] - self.xy[1], human_xy[0] - self.xy[0]) - self.yaw
            self._bearing_key = (human_xy, self.xy, self.yaw)
            self._bearing = math.atan2(math.sin(angle), math.cos(angle))
        return self._bearing

    def _neck_alpha(self, dt: float) -> float:
        """The neck's first-order step over ``dt``, kept for the last ``dt`` (every tick has the same)."""
        if dt != self._alpha_dt:
            self._alpha_dt, self._alpha = dt, 1.0 - math.exp(-dt / self.config.neck_time_constant_s)
        return self._alpha
