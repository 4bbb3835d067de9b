"""camera_publisher node: a webcam, video or image file as Pepper's top camera, for desk-testing perception.

Publishes what naoqi_driver2 does (``/camera/front/image_raw``, rgb8 320x240 at 10 fps, frame
``CameraTop_optical_frame``, reliable depth 10), so hri_perception's haar_fer runs unchanged;
``width:=640 height:=480`` is the top camera's VGA mode that ``hri_perception_robot.yaml`` expects.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.camera import FRAME_ID, image_fields
from socialdqn_common.runtime import BadInputLog, StartupError, declare, declare_text, run_node, steady_timer

CONVERSIONS = {"rgb8": cv2.COLOR_BGR2RGB, "bgr8": None, "mono8": cv2.COLOR_BGR2GRAY}  # from OpenCV's BGR


class FrameSource:
    """OpenCV frames (BGR) from a device index ("0"), a video file or a still image."""

    def __init__(self, source: str, loop: bool) -> None:
        self.source, self.loop = source, loop
        self.still: np.ndarray | None = None
        self.ended = False
        if source.strip().isdigit():
            self.capture = cv2.VideoCapture(int(source))
        else:
            if not Path(source).is_file():
                raise StartupError(f"camera_publisher: source {source!r} is neither a camera index nor a file")
            if cv2.haveImageReader(source):  # a still image: OpenCV would play it as a one-frame sequence
                self.still = cv2.imread(source, cv2.IMREAD_COLOR)
            self.capture = cv2.VideoCapture() if self.still is not None else cv2.VideoCapture(source)
        if self.still is None and not self.capture.isOpened():
            raise StartupError(f"camera_publisher: cannot open camera source {source!r} with OpenCV")

    def read(self) -> np.ndarray | None:
        """The next frame; None when a device fails to deliver or a file has ended (``ended`` is then set)."""
        if self.still is not None:
            return self.still
        ok, frame = self.capture.read()
        if ok:
            return frame
        if self.source.strip().isdigit():
            return None
        if self.loop and self.capture.set(cv2.CAP_PROP_POS_FRAMES, 0):
            ok, frame = self.capture.read()
            if ok:
                return frame
        self.ended = True
        return None

    def close(self) -> None:
        self.capture.release()


def to_image_fields(frame: np.ndarray, width: int, height: int, encoding: str) -> dict:
    """BGR frame -> sensor_msgs/Image fields at the requested size and encoding."""
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    if (frame.shape[1], frame.shape[0]) != (width, height):
        frame = cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA)
    code = CONVERSIONS[encoding]
    return image_fields(np.ascontiguousarray(cv2.cvtColor(frame, code) if code is not None else frame), encoding)


class CameraPublisherNode(Node):
    def __init__(self) -> None:
        super().__init__("camera_publisher")
        source = declare_text(self, "source", "0", "camera device index ('0') or a video/image file path")
        loop = declare(self, "loop", True, "start a video file again at its end")
        rate = declare(self, "rate_hz", 10.0, "frames per second (naoqi_driver2: 10)")
        self.width = declare(self, "width", 320, "published width (frames are resized; 640 = the robot's VGA)")
        self.height = declare(self, "height", 240, "published height (480 = the robot's VGA)")
        self.encoding = declare(self, "encoding", "rgb8", f"one of {tuple(CONVERSIONS)} (naoqi_driver2: rgb8)")
        if rate <= 0 or self.width <= 0 or self.height <= 0:
            raise StartupError(f"camera_publisher: rate_hz, width and height must be > 0, not {rate}, "
                               f"{self.width}, {self.height}")
        if self.encoding not in CONVERSIONS:
            raise StartupError(f"camera_publisher: encoding must be one of {tuple(CONVERSIONS)}, "
                               f"not {self.encoding!r}")
        self.frames = FrameSource(source, loop)
        self.publisher = self.create_publisher(Image, topics.CAMERA, QoSProfile(depth=10))
        self.bad_input = BadInputLog(self.get_logger())
        self.published = 0
        self.timer = steady_timer(self, 1.0 / rate, self.on_timer)
        self.get_logger().info(f"publishing {source!r} as {self.encoding} {self.width}x{self.height} "
                               f"at {rate:g} Hz on {topics.CAMERA}")

    def on_timer(self) -> None:
        frame = self.frames.read()
        if frame is None:
            if self.frames.ended:
                self.get_logger().info(f"end of {self.frames.source!r} after {self.published} frames (loop:=false)")
                self.timer.cancel()
            else:
                self.bad_input("camera read failed", f"no frame from device {self.frames.source}")
            return
        msg = Image(**to_image_fields(frame, self.width, self.height, self.encoding))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = FRAME_ID
        self.publisher.publish(msg)
        self.published += 1

    def close(self) -> None:
        self.frames.close()


def main(args: list[str] | None = None) -> int:
    return run_node(CameraPublisherNode, args)


if __name__ == "__main__":
    sys.exit(main())
