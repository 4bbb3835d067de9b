"""Touch and gaze events with their times, fed from qi callbacks and read by the running action.

qi delivers ALMemory events on its own threads; this log is the lock-protected hand-off, so an
action can ask "was the hand touched inside the offer window?" without racing the callback, and
:class:`TouchReport` is the same for the touch topic of the action that runs.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

HAND_KEYS = ("HandRightBackTouched", "HandRightLeftTouched", "HandRightRightTouched")
TOUCH_CHANGED = "TouchChanged"  # ALTouch: [[bodyPart, touched], ...]
RIGHT_HAND_PARTS = ("RArm", "RHand")
GAZE_STARTS = "GazeAnalysis/PersonStartsLookingAtRobot"
GAZE_STOPS = "GazeAnalysis/PersonStopsLookingAtRobot"
PERSON_LEFT = "PeoplePerception/JustLeft"  # ALPeoplePerception: a person (by id) is no longer tracked


def right_hand_changes(key: str, value: Any) -> list[tuple[str, bool]]:
    """(sensor, pressed) for each right-hand sensor an ALMemory event reports pressed or released."""
    if key in HAND_KEYS:
        try:
            return [(key, float(value) > 0.5)]
        except (TypeError, ValueError):
            return []
    if key == TOUCH_CHANGED and isinstance(value, list | tuple):
        return [(item[0], bool(item[1])) for item in value
                if isinstance(item, list | tuple) and len(item) == 2 and item[0] in RIGHT_HAND_PARTS]
    return []


def is_right_hand_touch(key: str, value: Any) -> bool:
    """Whether an ALMemory event says the right hand was touched (not released)."""
    return any(pressed for _, pressed in right_hand_changes(key, value))


class TouchReport:
    """``/pepper/hand_touch`` for one action: True at its first touch, False when it ends, in that order.

    Touches arrive on qi threads and the end on the action worker; both announce under one lock, so
    a touch landing as the action ends is announced before the release or not at all, never after it
    (which would leave the topic at True).
    """

    def __init__(self, announce: Callable[[bool], None]) -> None:
        self.announce = announce  # must not block: it runs under the lock
        self.lock = threading.Lock()
        self.touched = False
        self.ended = False

    def touch(self) -> None:
        with self.lock:
            if not self.touched and not self.ended:
                self.touched = True
                self.announce(True)

    def end(self) -> None:
        with self.lock:
            if self.touched and not self.ended:
                self.announce(False)
            self.ended = True


class SocialEvents:
    def __init__(self, clock: Callable[[], float] = time.monotonic, keep: int = 256) -> None:
        self.clock = clock
        self.changed = threading.Condition()
        self.touches: deque[float] = deque(maxlen=keep)
        self.gazes: deque[float] = deque(maxlen=keep)  # moments someone was seen looking at the robot
        self.lookers: set[Any] = set()  # ALGazeAnalysis's people looking at the robot now, by id
        self.held: set[str] = set()  # right-hand sensors pressed and not yet released

    def touch(self, sensor: str, pressed: bool) -> None:
        """A right-hand sensor pressed (a touch, at this moment) or released."""
        with self.changed:
            if pressed:
                self.held.add(sensor)
                self.touches.append(self.clock())
                self.changed.notify_all()
            else:
                self.held.discard(sensor)

    def gaze_seen(self) -> None:
        """Perception saw mutual gaze in a frame (one moment, no lasting state)."""
        with self.changed:
            self.gazes.append(self.clock())

    def set_looking(self, looking: bool, person: Any) -> bool:
        """ALGazeAnalysis: ``person`` starts (True) or stops (False) looking at the robot; returns whether
        anyone still looks. Kept per person: the operator looking away must not end the participant's gaze."""
        with self.changed:
            if looking:
                self.lookers.add(person)
                self.gazes.append(self.clock())
            else:
                self.lookers.discard(person)
            return bool(self.lookers)

    def forget_states(self) -> None:
        """After a reconnection: a stop or release event sent while the link was down never came."""
        with self.changed:
            self.lookers.clear()
            self.held.clear()

    @property
    def looking(self) -> bool:
        with self.changed:
            return bool(self.lookers)

    def gazed_between(self, start: float, end: float) -> bool:
        """Someone looked at the robot at some moment of [start, end] (already looking at start counts)."""
        with self.changed:
            return bool(self.lookers) or any(start <= t <= end for t in self.gazes)

    def wait_touch(self, start: float, deadline: float, cancelled: Callable[[], bool]) -> bool:
        """Block until a touch at or after ``start`` or until ``deadline`` (checks ``cancelled`` often); a hand
        already held then counts too (grabbed while the arm still came forward, and not let go)."""
        with self.changed:
            while True:
                if self.held or any(t >= start for t in self.touches):
                    return True
                remaining = deadline - self.clock()
                if remaining <= 0 or cancelled():
                    return False
                self.changed.wait(min(remaining, 0.05))
