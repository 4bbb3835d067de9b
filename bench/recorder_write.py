"""Recorder write throughput: BagWriter (mcap's writer, zstd chunks with CRCs) with the graph's real message mix.

Per simulated second the graph carries 10 camera images (320x240 mono8) and about 35 small
messages (ground truth, frame signals, tracked, gazing, statuses). Measured in process, without
DDS: this is what the recorder node costs on top of receiving the bytes.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from _common import machine
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from sim_human.env import SocialEnv
from socialdqn_common import topics
from socialdqn_common.messages import to_message
from socialdqn_common.records import FrameSignals
from socialdqn_data.bag import BagWriter

IMAGES = 3000


def sample_messages() -> tuple[list[bytes], bytes]:
    env = SocialEnv()
    env.reset(seed=0)
    images = []
    for i in range(50):
        env.tick()
        gray = env.render_frame()
        msg = Image(height=240, width=320, encoding="mono8", step=320, data=gray.tobytes())
        msg.header.stamp.sec = i
        images.append(serialize_message(msg))
    small = serialize_message(to_message(FrameSignals(stamp_ns=1797173000000000000, face_id="f3a9c1",
                                                      expression="happy", engagement=3)))
    return images, small


def run(compression: str, images: list[bytes], small: bytes) -> tuple[float, float, int]:
    folder = Path(tempfile.mkdtemp())
    writer = BagWriter(folder / "bag", compression)
    count, size = 0, 0
    start = time.perf_counter()
    for i in range(IMAGES):
        data = images[i % len(images)]
        writer.write_raw(topics.CAMERA, "sensor_msgs/msg/Image", i * 100_000_000, data)
        count, size = count + 1, size + len(data)
        for _ in range(3):
            writer.write_raw(topics.FRAME_SIGNALS, "socialdqn_msgs/msg/FrameSignals", i * 100_000_000, small)
            count, size = count + 1, size + len(small)
        if i % 100 == 0:
            writer.flush()
    writer.close()
    elapsed = time.perf_counter() - start
    on_disk = sum(f.stat().st_size for f in (folder / "bag").iterdir())
    shutil.rmtree(folder)
    return count / elapsed, size / elapsed / 1e6, on_disk


def main() -> int:
    images, small = sample_messages()
    print(f"machine: {machine()}")
    for compression in ("zstd", "none"):
        rate, mbps, on_disk = run(compression, images, small)
        print(f"recorder write, {compression:>4}: {rate:,.0f} msg/s, {mbps:,.0f} MB/s of messages, "
              f"{IMAGES / (rate / 4) if rate else 0:.1f} s for {IMAGES} images + {3 * IMAGES} strings, "
              f"{on_disk / 1e6:.1f} MB on disk (raw frames / disk = {IMAGES * 76800 / on_disk:.1f}); "
              f"{rate / 4 / 10:,.0f}x the graph's camera rate at rate 1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
