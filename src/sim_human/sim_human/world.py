"""The room: robot pose, named waypoints, the human's scripted route and spawn points.

SimDRLSR's ``Library.unity`` geometry is not published, so this is the recommended stand-in of
``docs/human-model.md`` §10: a 20 x 12 m hall, the robot at one end facing in (+x), waypoints
1-15 m away, a ``bernadette.txt``-like loop that passes the ``Robot`` marker 1 m in front of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ROBOT_XY = (0.0, 0.0)
ROBOT_YAW = 0.0  # the robot faces +x, into the hall (x from -1 to 19 m, y from -6 to 6 m)

ROBOT_MARKER = "Robot"  # the marker the Move reaction walks to: 1 m in front of the robot, wherever it stands
ROBOT_MARKER_M = 1.0

WAYPOINTS: dict[str, tuple[float, float]] = {
    ROBOT_MARKER: (ROBOT_MARKER_M, 0.0),  # where it is for the robot at ROBOT_XY, ROBOT_YAW
    "LibraryHall": (9.0, 0.5),
    "Counter1": (4.0, -4.5),
    "Counter2": (6.5, 4.0),
    "Shelf1": (11.0, -2.5),
    "Shelf2": (13.5, 3.0),
    "Window": (3.0, 4.5),
    "Exit1": (15.0, -5.0),
    "Exit2": (15.0, 5.0),
}


@dataclass(frozen=True)
class TaskCommand:
    """One line of a CmdBehaviors script: walk to a waypoint, or wait in place."""

    kind: str  # "walk" | "wait"
    waypoint: str = ""
    seconds: float = 0.0


# LibraryHall -> Counter2 -> Exit1 -> ... -> Robot -> Counter2 -> Exit2, as in bernadette.txt.
DEFAULT_ROUTE: tuple[TaskCommand, ...] = (
    TaskCommand("walk", "LibraryHall"),
    TaskCommand("walk", "Counter2"),
    TaskCommand("wait", seconds=2.0),
    TaskCommand("walk", "Exit1"),
    TaskCommand("walk", "Shelf1"),
    TaskCommand("wait", seconds=3.0),
    TaskCommand("walk", "Robot"),
    TaskCommand("wait", seconds=2.0),
    TaskCommand("walk", "Window"),
    TaskCommand("walk", "Counter2"),
    TaskCommand("walk", "Exit2"),
    TaskCommand("walk", "Shelf2"),
    TaskCommand("walk", "Counter1"),
    TaskCommand("wait", seconds=2.0),
)

# Eight spawn points: close (<= 2 m), middle (2-6 m) and far (> 6 m) from the robot.
SPAWN_POINTS: tuple[tuple[float, float], ...] = (
    (1.6, 0.7),
    (1.5, -1.0),
    (3.5, 1.5),
    (4.5, -2.0),
    (5.5, 0.5),
    (8.0, 1.0),
    (11.0, -3.0),
    (14.0, 2.0),
)


# (choice) ``robot_placement: random``: where a robot may stand, facing into the hall, as SimDRLSR's
# later client places the robot anew each episode: the hall's end (the fixed placement), its two long
# walls and the middle of the hall; each episode adds a heading jitter of +-ROBOT_YAW_JITTER.
ROBOT_PLACEMENTS: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0),
    (5.0, -5.5, math.pi / 2),
    (9.0, 5.5, -math.pi / 2),
    (12.0, -5.5, math.pi / 2),
    (7.0, 0.0, 0.0),
    (18.0, 0.0, math.pi),
)
ROBOT_YAW_JITTER = 0.3


@dataclass(frozen=True)
class Room:
    """The room at ``room_scale``: every hall coordinate (waypoints, spawn points, robot placements)
    times the scale about the robot's fixed place at the origin; the ``Robot`` marker stays 1 m in front."""

    waypoints: dict[str, tuple[float, float]]
    spawn_points: tuple[tuple[float, float], ...]
    robot_placements: tuple[tuple[float, float, float], ...]


def room(scale: float) -> Room:
    return Room(waypoints={name: (x * scale, y * scale) for name, (x, y) in WAYPOINTS.items() if name != ROBOT_MARKER},
                spawn_points=tuple((x * scale, y * scale) for x, y in SPAWN_POINTS),
                robot_placements=tuple((x * scale, y * scale, yaw) for x, y, yaw in ROBOT_PLACEMENTS))


def robot_marker(robot_xy: tuple[float, float], robot_yaw: float) -> tuple[float, float]:
    """The ``Robot`` waypoint of a robot standing at ``robot_xy`` facing ``robot_yaw``."""
    return (robot_xy[0] + ROBOT_MARKER_M * math.cos(robot_yaw), robot_xy[1] + ROBOT_MARKER_M * math.sin(robot_yaw))


def bearing_to(origin: tuple[float, float], target: tuple[float, float]) -> float:
    return math.atan2(target[1] - origin[1], target[0] - origin[0])


def wrap_angle(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def distance(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])
