"""What every SocialDQN node process shares: spin until Ctrl-C or SIGTERM, then shut down cleanly.

rclpy is imported here lazily so the rest of this package stays importable without ROS.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable
from typing import Any

from socialdqn_common.records import capped


class StartupError(RuntimeError):
    """A node cannot start (bad parameter, unusable checkpoint); the message says why."""


class _StopRequest:
    """Ctrl-C and SIGTERM only set a flag that the spin loop reads between callbacks.

    An exception raised from a signal handler could land inside a bag write (corrupting the chunk
    being closed) or inside ``close`` itself (leaving no metadata.yaml); a flag cannot.
    """

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, *_: Any) -> None:
        self.requested = True


def run_node(make_node: Callable[[], Any], args: list[str] | None = None) -> int:
    """Create the node, spin it until Ctrl-C/SIGTERM, and always close and destroy it.

    Returns 0 on a clean stop, 2 when the node refused to start (the reason is logged). A node class with
    ``DRAIN_ON_STOP_S`` goes on taking its callbacks for that long after the stop, before it is closed.
    """
    import rclpy
    import rclpy.executors
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    # our own handlers instead of rclpy's, which shuts the context down under a running callback
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopRequest()
    signal.signal(signal.SIGINT, stop)  # installed explicitly: background shells start us with SIGINT ignored
    signal.signal(signal.SIGTERM, stop)
    node = None
    code = 0
    try:
        node = make_node()
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop.requested:  # short waits, so a stop is seen within 0.2 s
            executor.spin_once(timeout_sec=0.2)
        # a node that keeps what it received (the recorder) first takes what is queued: one spin runs one callback
        drain_until = time.monotonic() + getattr(node, "DRAIN_ON_STOP_S", 0.0)
        while rclpy.ok() and time.monotonic() < drain_until:
            executor.spin_once(timeout_sec=0.05)
    except StartupError as error:
        print(f"[FATAL] {error}", file=sys.stderr, flush=True)
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return code


def declare(node: Any, name: str, default: Any, description: str = "") -> Any:
    """Declare a parameter with a description and return its value, of the default's type.

    A float parameter also takes an integer (``-p rate:=2``, ``offer_window_s: 8`` in YAML), which rclpy
    refuses with a traceback. A value of another type is a StartupError that names the parameter and
    the type it needs, never the value (rclpy's own message repeats it, and it may be a password).
    """
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import InvalidParameterTypeException

    numeric = isinstance(default, float)
    descriptor = ParameterDescriptor(description=description, dynamic_typing=numeric)
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        needed = {bool: "true or false", int: "an integer", str: "text"}.get(type(default), type(default).__name__)
        raise StartupError(f"{node.get_name()}: parameter {name} must be {needed}") from None
    if numeric:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StartupError(f"{node.get_name()}: parameter {name} must be a number, not a "
                               f"{type(value).__name__}")
        value = float(value)
    return value


def declare_text(node: Any, name: str, default: str, description: str = "") -> str:
    """A string parameter that also takes what YAML reads as a number: ``-p naoqi_version:=2.9``
    or ``-p source:=0`` arrive as a double or an integer, and are meant as text."""
    from rcl_interfaces.msg import ParameterDescriptor

    descriptor = ParameterDescriptor(description=description, dynamic_typing=True)
    return str(node.declare_parameter(name, default, descriptor).value)


def steady_timer(node: Any, period_s: float, callback: Callable[[], None]) -> Any:
    """A wall-clock (steady) timer: watchdogs must fire even when simulated time stops."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def leveled_log(logger: Any) -> Callable[[str, str], None]:
    """A ``log(level, message)`` for cores that choose the level at run time ("error", "warn", else info).

    rclpy ties every logging call site to one severity and raises ``ValueError`` (inside whatever
    callback is running, which ends the node) when the same line logs at another one; so each level
    has its own call site here, and no node writes ``{...}.get(level)(message)``.
    """

    def log(level: str, message: str) -> None:
        if level == "error":
            logger.error(message)
        elif level == "warn":
            logger.warning(message)
        else:
            logger.info(message)

    return log


class BadInputLog:
    """Log each distinct kind of bad input at most once per ``period_s`` (rclpy throttles per call site,
    which would hide a second, different problem), never repeating more than a few hundred
    characters of what the bad message carried."""

    def __init__(self, logger: Any, period_s: float = 5.0) -> None:
        self.logger = logger
        self.period_s = period_s
        self.last: dict[str, float] = {}

    def __call__(self, what: str, error: Exception | str) -> None:
        message = f"{what}: {capped(str(error))}"
        key = message[:80]
        now = time.monotonic()
        if now - self.last.get(key, -self.period_s) >= self.period_s:
            self.last[key] = now
            self.logger.error(message)


def report_dropped_frames(node: Any, counter: Any, period_s: float) -> None:
    """Warn every ``period_s`` wall seconds about camera frames ``counter`` (a
    :class:`socialdqn_common.camera.DroppedFrames`) found missing; silent while none are."""
    if period_s <= 0:
        return

    def report() -> None:
        line = counter.report()
        if line:
            node.get_logger().warning(line)

    steady_timer(node, period_s, report)
