"""The connection parameters every NAOqi-facing node declares, and the password kept out of sight."""

from __future__ import annotations

import os

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from socialdqn_common.runtime import StartupError, declare, declare_text

from pepper_bridge.naoqi_link import naoqi_url

PASSWORD_ENV = "NAOQI_PASSWORD"


def declare_connection(node: Node) -> tuple[str, str, str, str]:
    """(url, user, password, naoqi_version) from the node's parameters and ``NAOQI_PASSWORD``."""
    try:
        import qi  # noqa: F401 - checked here so a missing wheel is one clear line, not endless retries
    except ImportError as error:
        raise StartupError(f"{node.get_name()}: the qi package is missing ({error}); pip install qi==3.1.5 "
                           "(wheels for x86_64 Linux, CPython 3.7-3.12 only)") from None
    robot_ip = declare(node, "robot_ip", "", "Pepper's address (required unless naoqi_url is set)")
    version = declare_text(node, "naoqi_version", "2.5", "2.5: tcp 9559; 2.9: tcps 9503 + auth")
    url = declare(node, "naoqi_url", "", "explicit endpoint, overrides robot_ip/naoqi_version")
    user = declare_text(node, "user", "nao", "NAOqi 2.9 user")
    descriptor = ParameterDescriptor(description=f"NAOqi 2.9 password (prefer the {PASSWORD_ENV} variable)",
                                     dynamic_typing=True)
    password = node.declare_parameter("password", "", descriptor).value
    if not isinstance(password, str):  # YAML read it as a number, which may have changed it (1.50 -> 1.5)
        raise StartupError(f"{node.get_name()}: the password was read as a number, which can change it: quote it "
                           f"(-p password:=\"'...'\") or set {PASSWORD_ENV}")
    if password:  # keep it out of the parameter services (`ros2 param get`)
        node.set_parameters([Parameter("password", value="")])
    if not robot_ip and not url:
        raise StartupError(f"{node.get_name()}: needs robot_ip (or naoqi_url)")
    try:
        return naoqi_url(robot_ip, version, url), user, password or os.environ.get(PASSWORD_ENV, ""), version
    except ValueError as error:
        raise StartupError(f"{node.get_name()}: {error}") from None
