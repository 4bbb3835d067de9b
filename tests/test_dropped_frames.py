"""Camera frames a node expected but never got are counted from the gaps in their stamps, and said.

Under CPU load perception once published 1,755 fewer frame signals than the simulator's frames
without a word; every camera consumer now counts the gaps and warns.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from graph import NodeProcess, ros_env
from ros_probe import RosProbe
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.camera import DroppedFrames
from socialdqn_common.records import split_ns

MS = 1_000_000
BIN = Path(sys.executable).parent
DOMAIN = 25 + os.getpid() % 5


def counted(stamps_ms: list[int]) -> DroppedFrames:
    counter = DroppedFrames()
    for stamp in stamps_ms:
        counter.add(stamp * MS)
    return counter


def test_a_gap_of_k_periods_is_k_minus_one_dropped_frames() -> None:
    assert counted([0, 100, 200, 500, 600]).dropped == 2  # 300 and 400 never came
    assert counted([0, 100, 200, 300]).dropped == 0
    assert counted([1000, 1100, 2100]).dropped == 9


def test_jitter_is_not_a_drop_and_repeats_are_ignored() -> None:
    assert counted([0, 95, 205, 300, 390, 510]).dropped == 0
    assert counted([0, 100, 100, 200, 200]).dropped == 0


def test_one_late_frame_is_neither_a_drop_nor_the_period() -> None:
    """A camera node that stamps after a blocking read: one frame 40 ms late makes a 60 ms step. Taken
    for the period, it made every later 100 ms step one dropped frame (48 phantom drops in 5 s)."""
    stamps = [100 * k for k in range(50)]
    stamps[10] += 40
    counter = counted(stamps)
    assert (counter.dropped, counter.period_ns) == (0, 100 * MS)
    assert counted([*stamps, 5100, 5200]).dropped == 1  # 5000 never came


def test_a_clock_that_restarts_earlier_starts_afresh() -> None:
    """A restarted simulator's stamps go back: neither a drop nor a reason to miss later ones."""
    counter = counted([5000, 5100, 5200, 0, 100, 400])
    assert counter.dropped == 2


def test_report_says_what_is_new_and_the_totals_once() -> None:
    counter = counted([0, 100, 400])
    assert counter.report() == ("2 camera frames dropped since the last report (2 of 5 since start), judged "
                                "from gaps in the image stamps (one frame every 100 ms)")
    assert counter.report() is None
    for stamp in (500, 800):
        counter.add(stamp * MS)
    assert counter.report().startswith("2 camera frames dropped since the last report (4 of 9 since start)")



def test_a_report_right_after_a_restarted_clock_names_the_period_of_its_drops() -> None:
    """Drops, then a restarted simulator's first frame, then the report timer: the report used to
    take the minimum of the steps the restart had just cleared, and that exception ended every
    node counting drops (perception, agent, recorder) in CI."""
    counter = counted([0, 100, 400, 50])
    assert counter.report() == ("2 camera frames dropped since the last report (2 of 6 since start), judged "
                                "from gaps in the image stamps (one frame every 100 ms)")

def test_perception_warns_about_frames_it_never_got(tmp_path: Path) -> None:
    """The real node, fed 20 frames of a 10 Hz camera with 7 of them missing, says so, and has said it is ready;
    drops just before a restarted simulator's first frame are said too, and the node goes on."""
    argv = [str(BIN / "hri_perception"), "--ros-args", "-p", "use_sim_time:=false", "-p", "drop_report_s:=0.5"]
    node = NodeProcess("hri_perception", argv, ros_env(DOMAIN, tmp_path / "roslog"), tmp_path)
    probe = RosProbe("dropped_frames_test", DOMAIN)
    try:
        publisher = probe.node.create_publisher(Image, topics.CAMERA, 50)
        probe.until(lambda: publisher.get_subscription_count() > 0 and "perception ready" in node.text(),
                    "perception to subscribe and say it is ready")
        def send(indices: list[int]) -> None:
            for index in indices:
                image = Image(height=240, width=320, encoding="mono8", step=320, data=bytes(320 * 240))
                image.header.stamp.sec, image.header.stamp.nanosec = split_ns(1000 * 10**9 + index * 100 * MS)
                publisher.publish(image)
                probe.spin(0.05)

        send([*range(10), *range(17, 20)])  # frames 10..16 are lost on the way
        probe.until(lambda: "7 camera frames dropped" in node.text(), "the dropped-frames warning", 10)
        send([20, 23, -5000])  # two more lost, then a restarted simulator's first frame, and a pause
        probe.until(lambda: "2 camera frames dropped" in node.text(), "the warning after the restart", 10)
        probe.spin(1.0)  # two more report periods with the steps cleared
        assert node.process.poll() is None, node.text()
    finally:
        probe.close()
        assert node.stop() == 0
