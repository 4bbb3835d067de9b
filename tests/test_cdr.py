"""Serialised messages in every encapsulation ROS 2 writes (CDR and XCDR2, either byte order), built
byte by byte here, are read by the offline loader; the kinds ROS 2 does not write are refused by name."""

from __future__ import annotations

import struct

import bagfactory
import numpy as np
import pytest
from bagfactory import S, chain, write_bag
from socialdqn_common.reward import RewardTable
from socialdqn_data.bag import BagError, cdr_stamp_ns, decode_cdr, encapsulation, typestore
from socialdqn_data.dataset import load_steps

KINDS = {"CDR_BE": 0x00, "CDR_LE": 0x01, "CDR2_BE": 0x06, "CDR2_LE": 0x07}


def packed_image(kind: int, stamp_ns: int, value: int, width: int = 320, height: int = 240) -> bytes:
    """A mono8 sensor_msgs/Image, aligned as CDR and XCDR2 both align it (it has no 8-byte values)."""
    order = "<" if kind & 1 else ">"
    body = bytearray()

    def scalar(fmt: str, number: int) -> None:
        body.extend(b"\0" * (-len(body) % struct.calcsize(fmt)))
        body.extend(struct.pack(order + fmt, number))

    def string(text: str) -> None:
        scalar("I", len(text) + 1)
        body.extend(text.encode() + b"\0")

    sec, nanosec = divmod(stamp_ns, S)
    scalar("i", sec)
    scalar("I", nanosec)
    string("CameraTop_optical_frame")
    scalar("I", height)
    scalar("I", width)
    string("mono8")
    scalar("B", 0)
    scalar("I", width)
    scalar("I", width * height)
    body.extend(bytes([value]) * (width * height))
    return bytes((0, kind, 0, 0)) + bytes(body)


@pytest.mark.parametrize("name", KINDS)
def test_each_encapsulation_ros2_writes_is_decoded(name: str) -> None:
    raw = packed_image(KINDS[name], 1_700_000_012 * S + 345, 7, width=3, height=2)
    assert encapsulation(raw) == ("XCDR2" if "2" in name else "CDR", name.endswith("LE"))
    assert cdr_stamp_ns(raw) == 1_700_000_012 * S + 345
    image = decode_cdr(typestore(), raw, "sensor_msgs/msg/Image")
    assert (image.header.stamp.sec, image.header.stamp.nanosec) == (1_700_000_012, 345)
    assert (image.header.frame_id, image.width, image.height, image.step) == ("CameraTop_optical_frame", 3, 2, 3)
    assert image.encoding == "mono8" and list(image.data) == [7] * 6


def test_big_endian_eight_byte_values_decode_and_xcdr2_ones_are_refused() -> None:
    point = struct.pack(">3d", 1.5, -2.0, 3.25)
    decoded = decode_cdr(typestore(), bytes(4) + point, "geometry_msgs/msg/Point")
    assert (decoded.x, decoded.y, decoded.z) == (1.5, -2.0, 3.25)
    with pytest.raises(BagError, match="geometry_msgs/msg/Point in XCDR2 cannot be decoded"):
        decode_cdr(typestore(), bytes((0, 0x07, 0, 0)) + struct.pack("<3d", 1.5, -2.0, 3.25), "geometry_msgs/msg/Point")


@pytest.mark.parametrize(("kind", "name"), [(0x02, "PL_CDR_BE"), (0x03, "PL_CDR_LE"), (0x04, "XML"),
                                            (0x08, "D_CDR2_BE"), (0x09, "D_CDR2_LE"), (0x0A, "PL_CDR2_BE"),
                                            (0x0B, "PL_CDR2_LE"), (0x0101, "unknown")])
def test_other_encapsulations_are_refused_by_name(kind: int, name: str) -> None:
    raw = bytes((kind >> 8, kind & 0xFF, 0, 0)) + bytes(40)
    for read in (encapsulation, cdr_stamp_ns, lambda r: decode_cdr(typestore(), r, "sensor_msgs/msg/Image")):
        with pytest.raises(BagError, match=rf"encapsulation 0x{kind:04x} \({name}\) is not one ROS 2 writes"):
            read(raw)


@pytest.mark.parametrize("name", ["CDR_BE", "CDR2_LE", "CDR2_BE"])
def test_the_offline_loader_reads_camera_frames_in_each_encapsulation(tmp_path, monkeypatch, name: str) -> None:
    monkeypatch.setattr(bagfactory, "image", lambda stamp, value, size: packed_image(KINDS[name], stamp, value))
    steps, frames, report = load_steps([write_bag(tmp_path / "bag", chain(steps=2))], 4, RewardTable(),
                                       progress=False)
    assert report.used == 2 and not report.dropped and report.bad_images == 0
    frame = frames[steps[1].state[5]]  # stamped 17 s; bagfactory fills a frame with its stamp's seconds
    assert frame.shape == (198, 198) and np.all(frame == 17)


def test_a_bag_with_an_encapsulation_ros2_does_not_write_is_refused_naming_the_bag(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(bagfactory, "image", lambda stamp, value, size: packed_image(0x09, stamp, value))
    bag = write_bag(tmp_path / "bag", chain(steps=1))
    with pytest.raises(BagError, match=rf"{bag}: encapsulation 0x0009 \(D_CDR2_LE\)"):
        load_steps([bag], 4, RewardTable(), progress=False)
