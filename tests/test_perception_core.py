"""hri_perception's pure-Python core: REP-155 expressions, Image -> grey decoding, and the ground-truth relay.

These run in every perception and agent node, so mapping mistakes or a mis-decoded image would
silently corrupt the agent's state; they are checked here without rclpy.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hri_perception.expressions import (
    EKMAN_TO_EXPRESSION,
    EXPRESSION_TO_LABEL,
    EXPRESSIONS,
    UnknownExpression,
    expression_for,
    label_for,
)
from hri_perception.images import ImageError, image_to_gray
from hri_perception.relay import DISENGAGED, ENGAGED, GroundTruthRelay, signals_from_truth
from sim_human.camera import image_fields
from socialdqn_common.emotions import GROUP_TO_EKMAN, NO_FACE, group_label
from socialdqn_common.records import FrameSignals, GroundTruth


def image(width: int, height: int, encoding: str, data: bytes, step: int | None = None) -> SimpleNamespace:
    """A stand-in for sensor_msgs/Image with just the fields image_to_gray reads."""
    channels = 1 if encoding == "mono8" else 3
    return SimpleNamespace(height=height, width=width, encoding=encoding,
                           step=width * channels if step is None else step, data=data)


def truth(stamp: int, face: str = "enjoyment", engaged: bool = True, gaze: bool = True) -> GroundTruth:
    return GroundTruth(stamp_ns=stamp, face=face, mutual_gaze=gaze, engaged=engaged, human_id="fab12",
                       group="positive")


# --- expressions ---


@pytest.mark.parametrize("expression", EXPRESSIONS)
def test_expression_label_round_trip(expression: str) -> None:
    """Every REP-155 constant maps to a label and back, so the agent sees what perception published."""
    label = label_for(expression)
    assert expression_for(label) == expression


@pytest.mark.parametrize("expression", EXPRESSIONS)
def test_every_expression_label_is_grouped(expression: str) -> None:
    """The label an expression becomes must be one majority_class knows (else it is dropped as unknown)."""
    assert group_label(label_for(expression), 4) not in (None, NO_FACE)
    assert group_label(label_for(expression), 8) not in (None, NO_FACE)


def test_mapping_tables_only_use_known_expressions() -> None:
    """The two tables agree with the EXPRESSIONS list: no typo'd constant on either side."""
    assert set(EXPRESSION_TO_LABEL) == set(EXPRESSIONS)
    assert set(EKMAN_TO_EXPRESSION.values()) <= set(EXPRESSIONS)


@pytest.mark.parametrize(("group", "expression"), [("neutral", "neutral"), ("positive", "happy"), ("negative", "sad")])
def test_simulator_faces_are_published_as_their_rep155_expression(group: str, expression: str) -> None:
    """Each group's face (enjoyment for positive, sadness for negative) is the matching REP-155 constant,
    and the agent reads it back into the same group."""
    assert expression_for(GROUP_TO_EKMAN[group]) == expression
    assert group_label(label_for(expression), 4) == group


# msg_defs/README.md's expression -> label table (REP-155 constant, Ekman label)
CONTRACT_LABELS = [("happy", "happiness"), ("surprised", "surprise"), ("sad", "sadness"), ("angry", "anger"),
                   ("disgusted", "disgust"), ("scared", "fear"), ("neutral", "neutral")]


@pytest.mark.parametrize(("expression", "label"), CONTRACT_LABELS)
def test_expressions_and_ekman_labels_map_as_the_contract_says(expression: str, label: str) -> None:
    assert label_for(expression) == label
    assert expression_for(label) == expression


@pytest.mark.parametrize("label", sorted(EKMAN_TO_EXPRESSION))
def test_ekman_label_keeps_its_group(label: str) -> None:
    """Going through REP-155 must not move a label to another emotion class."""
    assert group_label(label_for(expression_for(label)), 4) == group_label(label, 4)


def test_no_face_is_the_empty_expression() -> None:
    """REP-155 has no 'no face' constant; "" stands for it in both directions."""
    assert expression_for(NO_FACE) == ""
    assert label_for("") == NO_FACE
    assert NO_FACE == "no_face"


@pytest.mark.parametrize("label", ["joy", "Neutral", "", "happy_face"])
def test_unknown_label_raises(label: str) -> None:
    """An unmapped detector label is an error, not a silent neutral."""
    with pytest.raises(UnknownExpression, match="no REP-155 expression"):
        expression_for(label)


@pytest.mark.parametrize("expression", ["happiness", "no_face", "confused", "HAPPY"])
def test_unknown_expression_raises(expression: str) -> None:
    """An expression outside the known constants is an error naming the accepted ones."""
    with pytest.raises(UnknownExpression, match="expected one of"):
        label_for(expression)


def test_unknown_expression_is_a_value_error() -> None:
    """Callers catching ValueError also catch it."""
    assert issubclass(UnknownExpression, ValueError)


# --- images ---


def test_mono8() -> None:
    """mono8 is returned as is, (height, width)."""
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4)
    out = image_to_gray(image(4, 3, "mono8", gray.tobytes()))
    assert out.shape == (3, 4) and out.dtype == np.uint8
    np.testing.assert_array_equal(out, gray)


def test_rgb8_grey_replicated_gives_the_grey_back() -> None:
    """naoqi_driver2 publishes rgb8; a grey frame replicated in 3 channels must decode to itself exactly."""
    rng = np.random.default_rng(0)
    gray = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    np.testing.assert_array_equal(image_to_gray(image(7, 5, "rgb8", rgb.tobytes())), gray)


@pytest.mark.parametrize("encoding", ["mono8", "rgb8"])
def test_sim_image_fields_round_trip(encoding: str) -> None:
    """What the sim publishes (sim_human.camera.image_fields) decodes back to the same grey frame."""
    gray = np.random.default_rng(1).integers(0, 256, (4, 6), dtype=np.uint8)
    fields = image_fields(gray, encoding)
    np.testing.assert_array_equal(image_to_gray(SimpleNamespace(**fields)), gray)


def test_rgb8_and_bgr8_channel_order() -> None:
    """The channel order is honoured: pure red weighs 0.299, pure blue 0.114 (ITU-R 601)."""
    red_in_rgb = image(1, 1, "rgb8", bytes([255, 0, 0]))
    blue_in_bgr = image(1, 1, "bgr8", bytes([255, 0, 0]))
    red_in_bgr = image(1, 1, "bgr8", bytes([0, 0, 255]))
    assert int(image_to_gray(red_in_rgb)[0, 0]) == 76
    assert int(image_to_gray(red_in_bgr)[0, 0]) == 76
    assert int(image_to_gray(blue_in_bgr)[0, 0]) == 29


def test_encoding_is_case_insensitive() -> None:
    """Some drivers write 'RGB8'."""
    assert image_to_gray(image(1, 1, "RGB8", bytes([9, 9, 9])))[0, 0] == 9


def test_padded_step_mono8() -> None:
    """Row padding (step > width) is dropped, not read as pixels."""
    rows = [bytes([1, 2, 3]) + b"\xff\xff", bytes([4, 5, 6]) + b"\xff\xff"]
    out = image_to_gray(image(3, 2, "mono8", b"".join(rows), step=5))
    np.testing.assert_array_equal(out, [[1, 2, 3], [4, 5, 6]])
    assert out.flags.c_contiguous


def test_padded_step_rgb8() -> None:
    """Padding after 3-channel rows is dropped too."""
    rows = [bytes([10] * 6) + b"\x00\x00\x00\x00", bytes([20] * 6) + b"\x00\x00\x00\x00"]
    out = image_to_gray(image(2, 2, "rgb8", b"".join(rows), step=10))
    np.testing.assert_array_equal(out, [[10, 10], [20, 20]])


def test_numpy_and_bytearray_data() -> None:
    """rosbags decodes data as a numpy array, rclpy as an array/bytes-like; both work."""
    gray = np.arange(6, dtype=np.uint8).reshape(2, 3)
    np.testing.assert_array_equal(image_to_gray(image(3, 2, "mono8", gray.reshape(-1))), gray)
    np.testing.assert_array_equal(image_to_gray(image(3, 2, "mono8", bytearray(gray.tobytes()))), gray)


def test_expect_size_is_width_height() -> None:
    """expect_size is (width, height): a matching size passes, a transposed one fails."""
    img = image(4, 3, "mono8", bytes(12))
    assert image_to_gray(img, expect_size=(4, 3)).shape == (3, 4)
    with pytest.raises(ImageError, match="image is 4x3, expected 3x4"):
        image_to_gray(img, expect_size=(3, 4))


@pytest.mark.parametrize("encoding", ["yuv422", "rgba8", "16UC1", "jpeg"])
def test_unsupported_encoding(encoding: str) -> None:
    """Encodings the stack cannot decode are named in the error."""
    with pytest.raises(ImageError, match="unsupported encoding"):
        image_to_gray(SimpleNamespace(height=1, width=1, encoding=encoding, step=4, data=bytes(4)))


@pytest.mark.parametrize(
    ("width", "height", "step", "size"),
    [(4, 3, 4, 11), (4, 3, 4, 13), (4, 3, 5, 12), (4, 3, 3, 9)],
    ids=["short", "long", "step-mismatch", "step-below-width"],
)
def test_data_length_must_match_step_times_height(width: int, height: int, step: int, size: int) -> None:
    """A truncated or mis-described buffer is rejected rather than reshaped into garbage."""
    with pytest.raises(ImageError, match="do not fit"):
        image_to_gray(image(width, height, "mono8", bytes(size), step=step))


@pytest.mark.parametrize(("width", "height"), [(0, 3), (3, 0), (0, 0), (-1, 2)])
def test_zero_size(width: int, height: int) -> None:
    """An empty image is an error."""
    with pytest.raises(ImageError, match="empty image"):
        image_to_gray(image(width, height, "mono8", b"", step=max(width, 0)))


def test_image_error_is_a_value_error() -> None:
    assert issubclass(ImageError, ValueError)


# --- ground-truth relay ---


def test_image_then_truth() -> None:
    """The truth arriving second completes the pair."""
    relay = GroundTruthRelay()
    assert relay.add_image(100) is None
    signals = relay.add_truth(truth(100))
    assert signals == FrameSignals(stamp_ns=100, face_id="fab12", expression="happy", gazing=True, engagement=3)
    assert not relay.images and not relay.truths and relay.unmatched == 0


def test_truth_then_image() -> None:
    """The image arriving second completes the pair too."""
    relay = GroundTruthRelay()
    assert relay.add_truth(truth(200, face="sadness", gaze=False)) is None
    signals = relay.add_image(200)
    assert signals is not None
    assert (signals.stamp_ns, signals.expression, signals.gazing) == (200, "sad", False)
    assert not relay.images and not relay.truths


def test_emits_once_per_stamp() -> None:
    """Interleaved stamps in both orders: one FrameSignals each, matched by stamp, none twice."""
    relay = GroundTruthRelay()
    emitted = [relay.add_image(1), relay.add_truth(truth(2)), relay.add_image(3), relay.add_truth(truth(1)),
               relay.add_image(2), relay.add_image(3), relay.add_truth(truth(3))]
    stamps = [signals.stamp_ns for signals in emitted if signals is not None]
    assert stamps == [1, 2, 3]
    assert not relay.images and not relay.truths and relay.unmatched == 0


def test_different_stamps_do_not_pair() -> None:
    """Pairing is by exact stamp; a near stamp waits."""
    relay = GroundTruthRelay()
    assert relay.add_image(1_000) is None
    assert relay.add_truth(truth(1_001)) is None


def test_no_face_gives_empty_signals() -> None:
    """No face: empty face_id/expression, no gaze, engagement unknown, whatever the truth's other flags."""
    signals = signals_from_truth(truth(5, face=NO_FACE, engaged=True, gaze=True))
    assert signals == FrameSignals(stamp_ns=5)
    assert (signals.face_id, signals.expression, signals.gazing, signals.engagement) == ("", "", False, 0)


@pytest.mark.parametrize(("engaged", "level"), [(True, 3), (False, 1)])
def test_engagement_levels(engaged: bool, level: int) -> None:
    """REP-155 EngagementLevel: ENGAGED = 3, DISENGAGED = 1."""
    signals = signals_from_truth(truth(5, engaged=engaged, gaze=False))
    assert signals.engagement == level
    assert (ENGAGED, DISENGAGED) == (3, 1)


def test_relayed_signals_are_valid_records() -> None:
    """What the relay emits passes the record's own validation on the agent side."""
    for face in (NO_FACE, "neutral", "enjoyment", "sadness"):
        signals = signals_from_truth(truth(9, face=face))
        assert FrameSignals.from_json(signals.to_json()) == signals


def test_unknown_face_label_raises() -> None:
    """A truth with a face the mapping does not know is an error the node can log."""
    relay = GroundTruthRelay()
    relay.add_image(1)
    with pytest.raises(UnknownExpression):
        relay.add_truth(truth(1, face="joy"))


def test_unmatched_images_age_out() -> None:
    """Beyond max_pending, the oldest waiting image is dropped and counted; its late truth no longer pairs."""
    relay = GroundTruthRelay(max_pending=2)
    for stamp in (1, 2, 3):
        assert relay.add_image(stamp) is None
    assert relay.unmatched == 1 and list(relay.images) == [2, 3]
    assert relay.add_truth(truth(1)) is None  # image 1 was dropped
    assert relay.add_truth(truth(3)) is not None
    assert relay.add_truth(truth(2)) is not None
    assert relay.unmatched == 1


def test_unmatched_truths_age_out() -> None:
    """Truths waiting for images are bounded the same way."""
    relay = GroundTruthRelay(max_pending=3)
    for stamp in range(10, 16):
        assert relay.add_truth(truth(stamp)) is None
    assert relay.unmatched == 3 and list(relay.truths) == [13, 14, 15]
    assert relay.add_image(10) is None
    assert relay.add_image(15) is not None


def test_pending_never_exceeds_max() -> None:
    """Memory stays bounded whatever arrives."""
    relay = GroundTruthRelay(max_pending=4)
    for stamp in range(50):
        relay.add_image(2 * stamp)
        relay.add_truth(truth(2 * stamp + 1))
        assert len(relay.images) <= 4 and len(relay.truths) <= 4
    assert relay.unmatched == 2 * (50 - 4)
