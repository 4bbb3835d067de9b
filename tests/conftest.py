"""Shared test settings: discovery isolation for any ROS process, small torch thread pools."""

from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

import torch  # noqa: E402

torch.set_num_threads(2)
