"""Running the node graph as separate OS processes, exactly as the README tells a user."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def readme_commands(block_name: str = "graph-commands") -> dict[str, list[str]]:
    """The by-hand commands of one of the README's command blocks, keyed by executable name."""
    text = README.read_text()
    block = re.search(rf"<!-- {block_name}.*?```bash\n(.*?)```", text, re.S)
    assert block, f"README.md lost its {block_name} block"
    commands = {}
    for line in block.group(1).strip().splitlines():
        argv = shlex.split(line)
        commands[Path(argv[0]).name] = argv
    return commands


def ros_env(domain_id: int, log_dir: Path) -> dict[str, str]:
    return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain_id),
            "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1"}


def with_params(argv: list[str], **params: object) -> list[str]:
    """Append ``-p name:=value`` (later ones win), replacing a value the README already sets."""
    argv = list(argv)
    for name, value in params.items():
        for i, token in enumerate(argv):
            if token.startswith(f"{name}:="):
                del argv[i - 1: i + 1]
                break
        argv += ["-p", f"{name}:={value}"]
    return argv


class NodeProcess:
    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_dir: Path) -> None:
        self.name = name
        self.argv = argv
        self.log = log_dir / f"{name}-{time.monotonic_ns()}.log"
        self.handle = open(self.log, "w")  # noqa: SIM115 - held open for the life of the process
        self.process = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=self.handle, stderr=subprocess.STDOUT,
                                        start_new_session=True)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        self.handle.close()
        return self.process.returncode


def wait_for(condition: Callable[[], bool], timeout: float, what: str, poll: float = 0.2) -> None:
    """Bounded polling, never a fixed sleep."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


STEP_LINE = re.compile(r"episode (\d+) step (\d+): (\w+) reward")


def steps_logged(processes: list[NodeProcess]) -> int:
    return sum(len(STEP_LINE.findall(p.text())) for p in processes)
