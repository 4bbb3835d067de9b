"""naoqi_camera node: Pepper's top camera through ALVideoDevice, for robots without naoqi_driver2.

naoqi_driver2 has no confirmed Jazzy binary (``docs/pepper.md`` §1). This node publishes what it
would (``/camera/front/image_raw``, rgb8 at 10 fps, frame ``CameraTop_optical_frame``, reliable
depth 10) from ``ALVideoDevice.getImageRemote``, over the same reconnecting qi link as the bridge,
and unsubscribes the camera on exit (NAOqi allows 6 subscriptions per name). ``resolution: vga``
(the robot params file's) gives 640x480, where the face detector finds heads twice as far away as
in naoqi_driver2's 320x240 (docs/robot.md); the network still sees 198x198.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.camera import FRAME_ID
from socialdqn_common.camera import NAOQI_RESOLUTIONS as RESOLUTIONS
from socialdqn_common.camera import image_fields as array_fields
from socialdqn_common.runtime import BadInputLog, StartupError, declare, leveled_log, run_node, steady_timer

from pepper_bridge.naoqi_link import NaoqiLink, NotConnected
from pepper_bridge.naoqi_params import declare_connection

TOP_CAMERA = 0
COLOR_SPACES = {"rgb8": (11, 3), "bgr8": (13, 3), "mono8": (0, 1)}  # kRGB, kBGR, kYuv (the Y plane: grey)


class CameraError(ValueError):
    """An image NAOqi returned that does not fit its own header."""


def image_fields(remote: Any, encoding: str, resolution: str = "qvga") -> dict[str, Any]:
    """``getImageRemote``'s [width, height, layers, colour space, s, µs, data, ...] -> Image fields."""
    width, height, layers, _, _, _, data = remote[:7]
    if (width, height) != RESOLUTIONS[resolution][1:]:
        raise CameraError(f"{width}x{height} image, subscribed {resolution} "
                          f"{RESOLUTIONS[resolution][1]}x{RESOLUTIONS[resolution][2]}")
    if isinstance(data, str):
        raise CameraError("image data arrived as text, not bytes (an old qi on the robot side?)")
    pixels = np.frombuffer(bytes(data), np.uint8)
    if pixels.size != width * height * layers or layers != COLOR_SPACES[encoding][1]:
        raise CameraError(f"{width}x{height}x{layers} image with {pixels.size} bytes, expected {encoding}")
    return array_fields(pixels.reshape((height, width, layers) if layers > 1 else (height, width)), encoding)


class NaoqiCameraNode(Node):
    def __init__(self) -> None:
        super().__init__("naoqi_camera")
        url, user, password, _ = declare_connection(self)
        rate = declare(self, "rate_hz", 10.0, "frames per second (naoqi_driver2: 10)")
        self.encoding = declare(self, "encoding", "rgb8", f"one of {tuple(COLOR_SPACES)}")
        self.subscriber_name = declare(self, "subscriber_name", "socialdqn_camera", "ALVideoDevice subscriber")
        self.resolution = declare(self, "resolution", "qvga", f"one of {tuple(RESOLUTIONS)} (naoqi_driver2: qvga)")
        if self.resolution not in RESOLUTIONS:
            raise StartupError(f"naoqi_camera: resolution must be one of {tuple(RESOLUTIONS)}, "
                               f"not {self.resolution!r}")
        if self.encoding not in COLOR_SPACES:
            raise StartupError(f"naoqi_camera: encoding must be one of {tuple(COLOR_SPACES)}, not {self.encoding!r}")
        if not 0 < rate <= 30:
            raise StartupError(f"naoqi_camera: rate_hz must be within (0, 30], not {rate}")
        self.rate = rate
        self.camera_handle = ""
        self.publisher = self.create_publisher(Image, topics.CAMERA, QoSProfile(depth=10))
        self.bad = BadInputLog(self.get_logger())
        self.link = NaoqiLink(url, user, password, [], lambda *_: None, self._subscribe, leveled_log(self.get_logger()))
        self.link.start()
        steady_timer(self, 1.0 / rate, self.on_timer)
        _, width, height = RESOLUTIONS[self.resolution]
        self.get_logger().info(f"naoqi_camera: {url}, top camera {self.resolution} {width}x{height} {self.encoding} "
                               f"at {rate:g} fps")

    def _subscribe(self) -> None:
        """After every (re)connection: a fresh ALVideoDevice subscription."""
        previous, self.camera_handle = self.camera_handle, ""
        self.camera_handle = subscribe_top_camera(self.link.service("ALVideoDevice"), self.subscriber_name, previous,
                                                  RESOLUTIONS[self.resolution][0], COLOR_SPACES[self.encoding][0],
                                                  max(1, round(self.rate)))  # NAOqi takes whole fps, 1 at least

    def on_timer(self) -> None:
        if not self.camera_handle or not self.link.connected.is_set():
            return
        try:
            remote = self.link.service("ALVideoDevice").getImageRemote(self.camera_handle)
            fields = image_fields(remote, self.encoding, self.resolution)
        except (NotConnected, RuntimeError) as error:
            self.link.note_failure(error)
            self.bad("no camera image from NAOqi", self.link.redact(str(error)))
            return
        except (CameraError, TypeError, ValueError) as error:
            self.bad("dropping camera image", error)
            return
        msg = Image(**fields)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = FRAME_ID
        self.publisher.publish(msg)

    def close(self) -> None:
        if self.camera_handle and self.link.connected.is_set():
            try:
                self.link.service("ALVideoDevice").unsubscribe(self.camera_handle)
            except (NotConnected, RuntimeError) as error:
                self.get_logger().error(self.link.redact(f"could not unsubscribe the camera: {error}"))
        self.link.close()


def subscribe_top_camera(video: Any, name: str, previous: str, resolution: int, color_space: int, fps: int) -> str:
    """A top-camera subscription's handle, the ``previous`` one ended first: a subscription outlives the
    client that lost its connection, and NAOqi takes only a few per name, so after a handful of Wi-Fi
    drops every new one would be refused."""
    if previous:
        with contextlib.suppress(RuntimeError):  # unknown to a restarted NAOqi: nothing to end
            video.unsubscribe(previous)
    return video.subscribeCamera(name, TOP_CAMERA, resolution, color_space, fps)


def main(args: list[str] | None = None) -> int:
    return run_node(NaoqiCameraNode, args)


if __name__ == "__main__":
    sys.exit(main())
