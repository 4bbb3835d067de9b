"""The Q-network matches the reference layer by layer and handles uint8 input exactly."""

from __future__ import annotations

import pytest
import torch
from socialdqn_agent.network import ImageOnlyDQN, SocialDQN, build_network

REFERENCE_KEYS = {
    "features.0", "features.1", "features.4", "features.5", "features.8", "features.9",
    "linear.0", "fc1.0", "fc2.0", "classifier.0",
}


def _prefixes(network: torch.nn.Module) -> set[str]:
    return {key.rsplit(".", 1)[0] for key in network.state_dict()}


def test_reference_parameter_count_and_keys() -> None:
    network = SocialDQN(num_emotions=4)
    assert network.parameter_count() == 552_020
    assert network.flat_size == 1600
    assert _prefixes(network) == REFERENCE_KEYS  # the unused image_classifier head is dropped


def test_image_only_variant_is_the_reference_image_classifier_path() -> None:
    network = ImageOnlyDQN()
    assert network.parameter_count() == 74_704 + 410_884
    assert _prefixes(network) == {k for k in REFERENCE_KEYS if k.startswith("features")} | {
        "image_classifier.0", "image_classifier.2"}


@pytest.mark.parametrize("classes", [2, 4, 8])
def test_emotion_classes_follow_the_config(classes: int) -> None:
    network = build_network(True, classes).eval()
    q = network(torch.zeros(3, 8, 198, 198, dtype=torch.uint8), torch.zeros(3, classes))
    assert q.shape == (3, 4)
    assert network.linear[0].in_features == classes


def test_uint8_input_equals_float_input_in_unit_range() -> None:
    torch.manual_seed(0)
    network = SocialDQN().eval()
    frames = torch.randint(0, 256, (2, 8, 198, 198), dtype=torch.uint8)
    emotion = torch.eye(4)[:2]
    with torch.no_grad():
        from_uint8 = network(frames, emotion)
        from_float = network(frames.float() / 255.0, emotion)
    torch.testing.assert_close(from_uint8, from_float, rtol=1e-4, atol=1e-5)


def test_emotion_changes_q_values_only_in_the_social_network() -> None:
    torch.manual_seed(0)
    frames = torch.randint(0, 256, (1, 8, 198, 198), dtype=torch.uint8)
    neutral, negative = torch.tensor([[0.0, 1, 0, 0]]), torch.tensor([[0.0, 0, 0, 1]])
    with torch.no_grad():
        social, image_only = SocialDQN().eval(), ImageOnlyDQN().eval()
        assert not torch.allclose(social(frames, neutral), social(frames, negative))
        assert torch.equal(image_only(frames, neutral), image_only(frames, negative))


@pytest.mark.parametrize("shape", [(1, 8, 100, 100), (1, 4, 198, 198), (8, 198, 198)])
def test_wrong_frame_shapes_are_refused(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="frames must be"):
        SocialDQN()(torch.zeros(shape, dtype=torch.uint8), torch.zeros(1, 4))


def test_wrong_emotion_width_is_refused() -> None:
    with pytest.raises(ValueError, match="emotion must be"):
        SocialDQN()(torch.zeros(1, 8, 198, 198, dtype=torch.uint8), torch.zeros(1, 3))


def test_a_reused_staging_tensor_gives_each_batch_its_own_q_values() -> None:
    torch.manual_seed(0)
    network = SocialDQN().eval()
    first, second = (torch.randint(0, 256, (2, 8, 198, 198), dtype=torch.uint8) for _ in range(2))
    emotion = torch.eye(4)[:2]
    with torch.no_grad():
        expected_first = network(first.float() / 255.0, emotion)  # the float path stages nothing
        expected_second = network(second.float() / 255.0, emotion)
        torch.testing.assert_close(network(first, emotion), expected_first, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(network(second, emotion), expected_second, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(network(first, emotion), expected_first, rtol=1e-4, atol=1e-5)
    assert len(network._staging) == 1  # one tensor for the shape, reused


def test_overwriting_a_staged_batch_still_to_be_backpropagated_raises() -> None:
    network = SocialDQN().train()
    frames = torch.randint(0, 256, (2, 8, 198, 198), dtype=torch.uint8)
    emotion = torch.eye(4)[:2]
    pending = network(frames, emotion).sum()
    network(frames, emotion)  # same shape: the staged input the first pass saved is overwritten
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        pending.backward()
