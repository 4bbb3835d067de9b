"""The test process's own rclpy context, in a domain of its own, spun only while a test waits."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


def spin_until_stopped(node: Any) -> int:
    """Spin a helper process's node until Ctrl-C or SIGTERM's shutdown, then tear down: its exit code."""
    from rclpy.executors import ExternalShutdownException

    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        rclpy.spin(node)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


class RosProbe:
    def __init__(self, name: str, domain_id: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def until(self, condition: Callable[[], Any], what: str, timeout: float = 20.0,
              every: Callable[[], None] | None = None) -> Any:
        """Spin until ``condition()`` is truthy and return it; ``every`` runs before each check (a re-publish)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if every is not None:
                every()
            self.spin()
            result = condition()
            if result:
                return result
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")

    def collect(self, msg_type: type, topic: str, qos: Any = 100) -> list[Any]:
        """Every message received on ``topic``, appended as it arrives."""
        received: list[Any] = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def call(self, srv_type: type, name: str, request: Any = None, timeout: float = 20.0) -> Any:
        client = self.node.create_client(srv_type, name)
        self.until(client.service_is_ready, f"service {name}", timeout)
        future = client.call_async(request if request is not None else srv_type.Request())
        self.until(future.done, f"the answer of {name}", timeout)
        self.node.destroy_client(client)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
