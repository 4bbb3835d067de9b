"""The bridge's bookkeeping, independent of ROS and of the backend: one command at a time.

Actions arriving while one runs are rejected (the agent waits for ``finished``); an episode
request (reset) preempts. Every command gets an id unique across bridge restarts, and only
statuses for ids this bridge issued are relayed, so a restarted bridge ignores stale ones.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from typing import Protocol

from socialdqn_msgs.records import ROBOT_COMMANDS, ActionStatus, EpisodeRequest, RobotCommand

STOPPED = "emergency stop active: call /pepper/resume to accept commands again"


class Backend(Protocol):
    """Runs commands on a body and reports their lifecycle through the ``report`` callback it was given."""

    name: str

    def execute(self, command: RobotCommand) -> None: ...

    def stop(self) -> str:
        """Emergency stop: end all motion now; returns what was done, for the service's answer."""
        ...

    def close(self) -> None: ...


class BridgeCore:
    def __init__(self, publish: Callable[[ActionStatus], None], now_ns: Callable[[], int],
                 action_timeout_s: float = 20.0) -> None:
        self.publish = publish
        self.now_ns = now_ns
        self.action_timeout_ns = int(action_timeout_s * 1e9)
        self.backend: Backend | None = None
        self.token = uuid.uuid4().hex[:6]
        self.counter = 0
        self.current: RobotCommand | None = None
        self.current_since = 0
        self.issued: set[str] = set()
        self.stopped = False  # after an emergency stop, every command is refused until resume()

    def _new(self, command: str, request: str = "") -> RobotCommand:
        self.counter += 1
        return RobotCommand(id=f"{self.token}-{self.counter}", command=command, request=request)

    def on_action(self, name: str, wall_ns: int) -> str | None:
        """Returns an error message for the log, or None."""
        if name not in ROBOT_COMMANDS[:4]:
            return f"unknown action {name!r}; expected one of {ROBOT_COMMANDS[:4]}"
        command = self._new(name)
        busy = f"busy with {self.current.command}" if self.current is not None else ""
        if self.stopped or busy:
            self._reject(command, STOPPED if self.stopped else busy)
            return None
        self._run(command, wall_ns)
        return None

    def on_episode(self, request: EpisodeRequest, wall_ns: int) -> None:
        command = self._new("reset", request.request)
        if self.stopped:
            self._reject(command, STOPPED)
            return
        self._run(command, wall_ns)

    def _reject(self, command: RobotCommand, why: str) -> None:
        self._publish_end(command, "rejected", why)

    def _publish_end(self, command: RobotCommand, state: str, why: str) -> None:
        """The bridge's own end of a command (rejected, or aborted on the backend's behalf)."""
        self.publish(ActionStatus(id=command.id, command=command.command, state=state, stamp_ns=self.now_ns(),
                                  detail=why, backend=self.backend.name, request=command.request))

    def _abort_current(self, why: str) -> RobotCommand:
        command, self.current = self.current, None
        self.issued.discard(command.id)  # a late status from the backend is then ignored
        self._publish_end(command, "aborted", why)
        return command

    def emergency_stop(self) -> str:
        """Abort the running command, stop the body, refuse commands until :meth:`resume`."""
        self.stopped = True
        if self.current is not None:
            self._abort_current("emergency stop")
        return self.backend.stop()

    def resume(self) -> str:
        was, self.stopped = self.stopped, False
        return "commands accepted again" if was else "was not stopped"

    def _run(self, command: RobotCommand, wall_ns: int) -> None:
        self.current, self.current_since = command, wall_ns
        self.issued.add(command.id)
        self.backend.execute(command)

    def on_backend_status(self, status: ActionStatus) -> None:
        if status.id not in self.issued:
            return
        if status.state in ("finished", "rejected", "aborted"):
            self.issued.discard(status.id)
            if self.current is not None and self.current.id == status.id:
                self.current = None
        self.publish(status)

    def check_timeout(self, wall_ns: int) -> str | None:
        """Give up on a command the backend never finished (e.g. the simulator was restarted)."""
        if self.current is None or wall_ns - self.current_since < self.action_timeout_ns:
            return None
        command = self._abort_current("backend timed out")
        return f"{command.command} ({command.id}) timed out after {self.action_timeout_ns / 1e9:g} s; aborted"
