"""Call a ``std_srvs/Trigger`` service and print its answer: the emergency stop without the ``ros2`` CLI.

    pepper_trigger /pepper/emergency_stop      # on a laptop with ROS: ros2 service call ... std_srvs/srv/Trigger
    pepper_trigger /pepper/resume
"""

from __future__ import annotations

import argparse
import sys

from socialdqn_common import topics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Call a std_srvs/Trigger service and print its answer.")
    parser.add_argument("service", nargs="?", default=topics.EMERGENCY_STOP)
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the service")
    args = parser.parse_args(argv)

    import rclpy
    from std_srvs.srv import Trigger

    rclpy.init()
    node = rclpy.create_node("pepper_trigger")
    try:
        client = node.create_client(Trigger, args.service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            print(f"error: no {args.service} service within {args.timeout:g} s (is pepper_bridge running, "
                  "in this ROS_DOMAIN_ID?)", file=sys.stderr)
            return 1
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done():
            print(f"error: {args.service} did not answer within {args.timeout:g} s", file=sys.stderr)
            return 1
        answer = future.result()
        print(f"{args.service}: {'ok' if answer.success else 'FAILED'}: {answer.message}")
        return 0 if answer.success else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
