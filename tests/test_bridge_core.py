"""BridgeCore, pepper_bridge's bookkeeping: one command at a time, resets preempt, only its own ids relayed.

The agent trusts /pepper/action_status to tell it when an action is over, so a status that is
lost, duplicated from a previous bridge, or never sent would stall or confuse an episode.
"""

from __future__ import annotations

import pytest
from pepper_bridge.core import BridgeCore
from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest, RecordError, RobotCommand

NS = 1_000_000_000
CLOCK_NS = 42_000


class FakeBackend:
    """Records what the core asks it to execute."""

    name = "fake"

    def __init__(self) -> None:
        self.commands: list[RobotCommand] = []

    def execute(self, command: RobotCommand) -> None:
        self.commands.append(command)

    def close(self) -> None:
        pass


_ids = iter(range(1, 10**9))


def act(name: str, agent: str = "a1") -> ActionCommand:
    """An agent's action command with a fresh id."""
    return ActionCommand(id=f"{agent}-{next(_ids)}", action=name, agent=agent)


def make_core(timeout_s: float = 20.0) -> tuple[BridgeCore, FakeBackend, list[ActionStatus]]:
    published: list[ActionStatus] = []
    core = BridgeCore(published.append, lambda: CLOCK_NS, action_timeout_s=timeout_s)
    backend = FakeBackend()
    core.backend = backend
    return core, backend, published


def status(command: RobotCommand, state: str, stamp_ns: int = 7) -> ActionStatus:
    """A status as the backend would report it for ``command``."""
    return ActionStatus(id=command.id, command=command.command, state=state, stamp_ns=stamp_ns,
                        request=command.request, backend="fake")


def test_action_is_executed_with_a_unique_id() -> None:
    """Each action goes to the backend once, with an id the core never reuses."""
    core, backend, published = make_core()
    ids = []
    for name in ("wait", "look", "wave", "handshake"):
        sent = act(name)
        assert core.on_action(sent, wall_ns=0) is None
        command = backend.commands[-1]
        assert command.command == name and command.request == sent.id
        assert command.id.startswith(core.token)
        core.on_backend_status(status(command, "finished"))
        ids.append(command.id)
    assert len(backend.commands) == 4
    assert len(set(ids)) == 4
    assert [s.state for s in published] == ["finished"] * 4


def test_executed_command_is_a_valid_record() -> None:
    """What the backend receives survives the wire."""
    core, backend, _ = make_core()
    core.on_action(act("wave"), wall_ns=0)
    (command,) = backend.commands
    assert RobotCommand.from_json(command.to_json()) == command


@pytest.mark.parametrize("name", ["dance", "reset", "", "WAVE"])
def test_unknown_action_is_refused_at_the_wire(name: str) -> None:
    """Bad /socialdqn/action data never reaches the core; reset only comes through an episode request."""
    with pytest.raises(RecordError, match="action_command.action must be one of"):
        ActionCommand.from_json(f'{{"id": "a1-1", "action": "{name}", "agent": "a1"}}')


def test_second_action_while_busy_is_rejected() -> None:
    """The agent waits for 'finished'; an action sent meanwhile is rejected, not queued or executed."""
    core, backend, published = make_core()
    core.on_action(act("look"), wall_ns=0)
    first = backend.commands[0]
    assert core.on_action(act("wave"), wall_ns=1) is None
    assert len(backend.commands) == 1
    (rejected,) = published
    assert (rejected.command, rejected.state, rejected.backend) == ("wave", "rejected", "fake")
    assert rejected.id != first.id and rejected.id.startswith(core.token)
    assert "busy" in rejected.detail and "look" in rejected.detail
    assert rejected.stamp_ns == CLOCK_NS
    assert core.current is first


def test_rejected_id_is_not_relayed_later() -> None:
    """A rejected command was never issued, so a backend status with its id is not relayed."""
    core, backend, published = make_core()
    core.on_action(act("look"), wall_ns=0)
    core.on_action(act("wave"), wall_ns=1)
    rejected_id = published[0].id
    core.on_backend_status(ActionStatus(id=rejected_id, command="wave", state="started", stamp_ns=1))
    assert len(published) == 1


def test_episode_request_preempts_and_carries_the_request() -> None:
    """A reset is executed even while an action runs, with the agent's request string for the echo."""
    core, backend, published = make_core()
    core.on_action(act("handshake"), wall_ns=0)
    action = backend.commands[0]
    core.on_episode(EpisodeRequest(request="agent-3/ep7", episode=7), wall_ns=5)
    assert len(backend.commands) == 2
    reset = backend.commands[1]
    assert (reset.command, reset.request) == ("reset", "agent-3/ep7")
    assert reset.id != action.id and reset.id.startswith(core.token)
    assert core.current is reset
    assert published == []  # the backend reports the abort and the reset itself


def test_preempted_action_abort_is_relayed_without_freeing_the_reset() -> None:
    """The backend's 'aborted' for the preempted action is relayed, but the reset still holds the core."""
    core, backend, published = make_core()
    core.on_action(act("wave"), wall_ns=0)
    core.on_episode(EpisodeRequest(request="r1", episode=1), wall_ns=1)
    action, reset = backend.commands
    core.on_backend_status(status(action, "aborted"))
    assert published[-1].id == action.id and published[-1].state == "aborted"
    assert core.current is reset
    core.on_action(act("look"), wall_ns=2)
    assert published[-1].state == "rejected" and len(backend.commands) == 2
    core.on_backend_status(status(reset, "started"))
    core.on_backend_status(status(reset, "finished"))
    assert [s.state for s in published[-2:]] == ["started", "finished"]
    assert published[-1].request == "r1"
    assert core.current is None
    core.on_action(act("look"), wall_ns=3)
    assert backend.commands[-1].command == "look"


def test_episode_request_when_idle() -> None:
    """A reset with nothing running is simply executed."""
    core, backend, _ = make_core()
    core.on_episode(EpisodeRequest(request="q", episode=0), wall_ns=0)
    (reset,) = backend.commands
    assert reset.command == "reset" and core.current is reset


def test_stale_status_of_a_previous_bridge_is_not_relayed() -> None:
    """After a bridge restart the backend may still report old ids; they must not reach the agent."""
    core, backend, published = make_core()
    core.on_action(act("wave"), wall_ns=0)
    (command,) = backend.commands
    previous = BridgeCore(lambda _: None, lambda: 0)
    for state in ("started", "finished", "aborted"):
        core.on_backend_status(ActionStatus(id=f"{previous.token}-1", command="wave", state=state, stamp_ns=1))
    assert published == []
    assert core.current is command  # a stale 'finished' does not free the core


def test_issued_statuses_are_relayed_and_finished_frees() -> None:
    """started is relayed and keeps the core busy; finished is relayed and frees it."""
    core, backend, published = make_core()
    core.on_action(act("wave"), wall_ns=0)
    (command,) = backend.commands
    started = status(command, "started")
    core.on_backend_status(started)
    assert published == [started] and core.current is command
    finished = status(command, "finished", stamp_ns=9)
    core.on_backend_status(finished)
    assert published == [started, finished]
    assert core.current is None
    core.on_action(act("look"), wall_ns=1)
    assert len(backend.commands) == 2


@pytest.mark.parametrize("state", ["rejected", "aborted"])
def test_backend_rejection_or_abort_frees(state: str) -> None:
    """Any final state from the backend ends the command."""
    core, backend, published = make_core()
    core.on_action(act("handshake"), wall_ns=0)
    core.on_backend_status(status(backend.commands[0], state))
    assert published[-1].state == state and core.current is None


def test_duplicate_final_status_is_relayed_once() -> None:
    """Once a command has ended its id is forgotten, so a repeated 'finished' is not relayed twice."""
    core, backend, published = make_core()
    core.on_action(act("wave"), wall_ns=0)
    finished = status(backend.commands[0], "finished")
    core.on_backend_status(finished)
    core.on_backend_status(finished)
    assert published == [finished]


def test_check_timeout_aborts_after_action_timeout() -> None:
    """A command the backend never finishes is aborted after action_timeout_s of wall time."""
    core, backend, published = make_core(timeout_s=2.5)
    start = 1_000 * NS
    core.on_action(act("wave"), wall_ns=start)
    (command,) = backend.commands
    assert core.check_timeout(start + int(2.5 * NS) - 1) is None
    assert published == [] and core.current is command
    warning = core.check_timeout(start + int(2.5 * NS))
    assert isinstance(warning, str) and "timed out" in warning and command.id in warning and "2.5" in warning
    (aborted,) = published
    assert (aborted.id, aborted.command, aborted.state, aborted.backend) == (command.id, "wave", "aborted", "fake")
    assert aborted.stamp_ns == CLOCK_NS and "timed out" in aborted.detail
    assert core.current is None
    assert core.check_timeout(start + 100 * NS) is None  # only once
    core.on_backend_status(status(command, "finished"))  # a late finish is no longer relayed
    assert published == [aborted]


def test_check_timeout_of_a_reset_echoes_the_request() -> None:
    """An aborted reset still tells the agent which episode request it was."""
    core, _, published = make_core(timeout_s=1.0)
    core.on_episode(EpisodeRequest(request="agent-1/ep4", episode=4), wall_ns=0)
    assert core.check_timeout(NS) is not None
    assert published[-1].command == "reset" and published[-1].request == "agent-1/ep4"


def test_check_timeout_idle_is_silent() -> None:
    """Nothing running: nothing to abort."""
    core, _, published = make_core(timeout_s=0.0)
    assert core.check_timeout(10**18) is None and published == []


def test_timeout_counts_from_the_current_command() -> None:
    """The clock restarts for each command, so a new action after a finished one has its full time."""
    core, backend, published = make_core(timeout_s=1.0)
    core.on_action(act("wave"), wall_ns=0)
    core.on_backend_status(status(backend.commands[0], "finished"))
    core.on_action(act("look"), wall_ns=5 * NS)
    assert core.check_timeout(5 * NS + NS // 2) is None
    assert core.check_timeout(6 * NS) is not None


def test_two_cores_have_different_tokens() -> None:
    """Ids are unique across bridge restarts because each core draws its own token."""
    tokens = {BridgeCore(lambda _: None, lambda: 0).token for _ in range(5)}
    assert len(tokens) == 5
    first, second = make_core(), make_core()
    first[0].on_action(act("wave"), wall_ns=0)
    second[0].on_action(act("wave"), wall_ns=0)
    assert first[1].commands[0].id != second[1].commands[0].id


def test_every_relayed_status_carries_the_agents_request_id() -> None:
    """The agent matches statuses on its own command id: the core echoes it even when a backend does not."""
    core, backend, published = make_core()
    sent = act("wave")
    core.on_action(sent, wall_ns=0)
    command = backend.commands[0]
    for state in ("started", "finished"):
        core.on_backend_status(ActionStatus(id=command.id, command="wave", state=state, stamp_ns=1, request=""))
    assert [(s.state, s.request) for s in published] == [("started", sent.id), ("finished", sent.id)]
    core.on_action(act("look"), wall_ns=1)
    core.on_action(busy := act("wave"), wall_ns=2)  # rejected by the core itself: echoed too
    assert (published[-1].state, published[-1].request) == ("rejected", busy.id)


def test_a_second_agent_is_refused_while_the_first_is_on_the_graph() -> None:
    """Two agents on one robot: the newcomer's commands are rejected, said once, and nothing it sends runs."""
    agents = [2]
    published: list[ActionStatus] = []
    core = BridgeCore(published.append, lambda: CLOCK_NS, agents_on_graph=lambda: agents[0])
    core.backend = backend = FakeBackend()
    assert core.on_episode(EpisodeRequest(request="a1:1", episode=1, agent="a1"), wall_ns=0) is None
    notes = [core.on_episode(EpisodeRequest(request=f"a2:{k}", episode=k, agent="a2"), wall_ns=k) for k in (1, 2)]
    notes.append(core.on_action(act("wave", agent="a2"), wall_ns=3))
    assert "refusing the commands of agent a2" in notes[0] and "a1 drives this robot" in notes[0]
    assert notes[1:] == [None, None]  # one line, not one per command
    assert [c.request for c in backend.commands] == ["a1:1"]  # a2 never reached the robot
    assert [(s.state, s.request) for s in published] == [("rejected", "a2:1"), ("rejected", "a2:2"),
                                                         ("rejected", published[2].request)]
    assert all("a1 drives this robot" in s.detail for s in published)
    agents[0] = 1  # a1 has left the graph: a2 takes over
    note = core.on_episode(EpisodeRequest(request="a2:3", episode=3, agent="a2"), wall_ns=4)
    assert "a2 takes over from agent a1" in note
    assert [c.request for c in backend.commands] == ["a1:1", "a2:3"]
    agents[0] = 2
    core.on_action(act("look", agent="a1"), wall_ns=5)  # the old owner, back again, is now the intruder
    assert published[-1].state == "rejected" and "a2 drives this robot" in published[-1].detail
