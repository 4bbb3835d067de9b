"""Shared test settings: discovery isolation for any ROS process, small torch thread pools, and a
real checkpoint for the tests that run the node graph."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(2)


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real (barely trained) checkpoint, as `make run` would leave one."""
    runs = tmp_path_factory.mktemp("runs")
    subprocess.run([Path(sys.executable).parent / "socialdqn", "train", "--preset", "fast", "--episodes", "2",
                    "--runs-dir", runs, "--no-progress"], check=True, capture_output=True, timeout=300)
    return runs / "latest"
