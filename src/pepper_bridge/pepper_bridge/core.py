"""The bridge's bookkeeping, independent of ROS and of the backend: one command at a time.

Actions arriving while one runs are rejected (the agent waits for ``finished``); an episode
request (reset) preempts. Every command gets an id unique across bridge restarts, and only
statuses for ids this bridge issued are relayed, so a restarted bridge ignores stale ones; each
relayed status carries the id of the agent's request it answers (``request``).

One robot has one acting agent: the bridge obeys the first agent it hears from and rejects the
commands of any other while that one is still on the ROS graph, so two agents cannot take turns
resetting each other's episodes. When the owner has left the graph, the next agent takes over.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest, RobotCommand

STOPPED = "emergency stop active: call /pepper/resume to accept commands again"


@dataclass(frozen=True)
class StopResult:
    """What an emergency stop achieved: ``stopped`` is the service's ``success``, ``detail`` its message."""

    stopped: bool  # False: the body may still move (NAOqi unreachable, a motion call unanswered)
    detail: str


class Backend(Protocol):
    """Runs commands on a body and reports their lifecycle through the ``report`` callback it was given."""

    name: str

    def execute(self, command: RobotCommand) -> None: ...

    def stop(self) -> StopResult:
        """Emergency stop: end all motion now, and let nothing move the body until :meth:`resume`."""
        ...

    def resume(self) -> None:
        """The emergency stop is over: the body may be moved again, by commands executed from now on."""
        ...

    def close(self) -> None: ...


class BridgeCore:
    def __init__(self, publish: Callable[[ActionStatus], None], now_ns: Callable[[], int],
                 action_timeout_s: float = 20.0, agents_on_graph: Callable[[], int] = lambda: 1) -> None:
        """``agents_on_graph`` counts the agents on the ROS graph (publishers of episode requests);
        the default, one, suits a core without a graph, where a new agent always takes over."""
        self.publish = publish
        self.now_ns = now_ns
        self.action_timeout_ns = int(action_timeout_s * 1e9)
        self.agents_on_graph = agents_on_graph
        self.backend: Backend | None = None
        self.token = uuid.uuid4().hex[:6]
        self.counter = 0
        self.current: RobotCommand | None = None
        self.current_since = 0
        self.issued: dict[str, RobotCommand] = {}
        self.owner: str | None = None  # the agent this bridge obeys
        self.refused: set[str] = set()  # agents already told (once) that another one drives the robot
        self.stopped = False  # after an emergency stop, every command is refused until resume()

    def _new(self, command: str, request: str) -> RobotCommand:
        self.counter += 1
        return RobotCommand(id=f"{self.token}-{self.counter}", command=command, request=request)

    def on_action(self, action: ActionCommand, wall_ns: int) -> str | None:
        """Run or reject one action; returns a line for the log when the bridge changes or refuses its agent."""
        command = self._new(action.action, action.id)
        admitted, note = self._admit(action.agent, command)
        if admitted:
            busy = f"busy with {self.current.command}" if self.current is not None else ""
            if self.stopped or busy:
                self._reject(command, STOPPED if self.stopped else busy)
            else:
                self._run(command, wall_ns)
        return note

    def on_episode(self, request: EpisodeRequest, wall_ns: int) -> str | None:
        """Reset (preempting the running command) or reject; returns a log line as :meth:`on_action`."""
        command = self._new("reset", request.request)
        admitted, note = self._admit(request.agent, command)
        if admitted:
            if self.stopped:
                self._reject(command, STOPPED)
            else:
                self._run(command, wall_ns)
        return note

    def _admit(self, agent: str, command: RobotCommand) -> tuple[bool, str | None]:
        """Whether ``agent`` may command the robot (a refused command is rejected here), and a line
        for the log: when an agent takes over, and the first time each other agent is refused."""
        if self.owner is None or agent == self.owner:
            self.owner = agent
            return True, None
        if self.agents_on_graph() <= 1:  # the owner has left the graph: the newcomer takes over
            previous, self.owner = self.owner, agent
            self.refused.discard(agent)
            return True, f"agent {agent or '(unnamed)'} takes over from agent {previous or '(unnamed)'}, " \
                         f"which has left the ROS graph"
        why = f"agent {self.owner or '(unnamed)'} drives this robot (one robot, one acting agent)"
        self._reject(command, why)
        if agent in self.refused:
            return False, None
        self.refused.add(agent)
        return False, f"refusing the commands of agent {agent or '(unnamed)'}: {why}; stop one of the two"

    def _reject(self, command: RobotCommand, why: str) -> None:
        self._publish_end(command, "rejected", why)

    def _publish_end(self, command: RobotCommand, state: str, why: str) -> None:
        """The bridge's own end of a command (rejected, or aborted on the backend's behalf)."""
        self.publish(ActionStatus(id=command.id, command=command.command, state=state, stamp_ns=self.now_ns(),
                                  detail=why, backend=self.backend.name, request=command.request))

    def _abort_current(self, why: str) -> RobotCommand:
        command, self.current = self.current, None
        self.issued.pop(command.id, None)  # a late status from the backend is then ignored
        self._publish_end(command, "aborted", why)
        return command

    def emergency_stop(self) -> StopResult:
        """Abort the running command, stop the body, refuse commands until :meth:`resume`."""
        self.stopped = True
        if self.current is not None:
            self._abort_current("emergency stop")
        return self.backend.stop()

    def resume(self) -> str:
        was, self.stopped = self.stopped, False
        if was:
            self.backend.resume()
        return "commands accepted again" if was else "was not stopped"

    def _run(self, command: RobotCommand, wall_ns: int) -> None:
        self.current, self.current_since = command, wall_ns
        self.issued[command.id] = command
        self.backend.execute(command)

    def on_backend_status(self, status: ActionStatus) -> None:
        command = self.issued.get(status.id)
        if command is None:
            return
        if status.state in ("finished", "rejected", "aborted"):
            del self.issued[status.id]
            if self.current is not None and self.current.id == status.id:
                self.current = None
        status.request = command.request  # whatever the backend sent, the agent matches on its own id
        self.publish(status)

    def check_timeout(self, wall_ns: int) -> str | None:
        """Give up on a command the backend never finished (e.g. the simulator was restarted)."""
        if self.current is None or wall_ns - self.current_since < self.action_timeout_ns:
            return None
        command = self._abort_current("backend timed out")
        return f"{command.command} ({command.id}) timed out after {self.action_timeout_ns / 1e9:g} s; aborted"
