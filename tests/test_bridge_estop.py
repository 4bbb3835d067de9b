"""BridgeCore's emergency stop: the backend's own structured answer, and the backend reopened only by a resume.

The service's ``success`` tells the operator whether the robot may still move, so it must be what the
backend reports, never guessed from the wording of its message.
"""

from __future__ import annotations

from pepper_bridge.core import BridgeCore, StopResult
from socialdqn_common.records import ActionCommand, ActionStatus, RobotCommand


class StoppableBackend:
    """Records executed commands, stops and resumes; answers each stop with a result the test chose."""

    name = "fake"

    def __init__(self, answer: StopResult) -> None:
        self.answer = answer
        self.calls: list[str] = []

    def execute(self, command: RobotCommand) -> None:
        self.calls.append(f"execute {command.command}")

    def stop(self) -> StopResult:
        self.calls.append("stop")
        return self.answer

    def resume(self) -> None:
        self.calls.append("resume")

    def close(self) -> None:
        pass


def make_core(answer: StopResult) -> tuple[BridgeCore, StoppableBackend, list[ActionStatus]]:
    published: list[ActionStatus] = []
    core = BridgeCore(published.append, lambda: 7)
    core.backend = StoppableBackend(answer)
    return core, core.backend, published


def test_a_failed_stop_is_reported_as_failed_whatever_its_words():
    failed = StopResult(False, "NAOqi unreachable: motion may go on")  # no "could not" in it
    core, backend, _ = make_core(failed)
    assert core.emergency_stop() == StopResult(False, "NAOqi unreachable: motion may go on")
    assert backend.calls == ["stop"]


def test_the_stop_aborts_the_running_command_and_only_a_resume_reopens_the_backend():
    core, backend, published = make_core(StopResult(True, "all motion stopped"))
    core.on_action(ActionCommand(id="a-1", action="wave", agent="a"), wall_ns=0)
    assert core.emergency_stop().stopped
    core.on_action(ActionCommand(id="a-2", action="look", agent="a"), wall_ns=0)
    assert [(s.request, s.state) for s in published] == [("a-1", "aborted"), ("a-2", "rejected")]
    assert core.resume() == "commands accepted again"
    assert core.resume() == "was not stopped"  # a second resume does not reopen anything again
    core.on_action(ActionCommand(id="a-3", action="look", agent="a"), wall_ns=0)
    assert backend.calls == ["execute wave", "stop", "resume", "execute look"]
