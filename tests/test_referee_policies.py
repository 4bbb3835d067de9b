"""``socialdqn referee add-policy``: another run judged on an existing study's own frame files."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch
from bagfactory import S
from hri_perception.images import image_to_gray
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, network_meta, save_checkpoint
from socialdqn_agent.cli import main
from socialdqn_agent.config import build_config
from socialdqn_agent.network import build_network
from socialdqn_referee.errors import StudyError
from socialdqn_referee.export import export_study
from socialdqn_referee.policies import add_policy, read_frame, scenario_state
from socialdqn_referee.server import create_app
from test_referee_export import mixed_bag


def brightness_run(folder: Path) -> Path:
    """A run whose greedy action climbs wait -> look -> wave -> handshake with g, a weighted mean brightness of
    its frames (frame k weighs k + 1, so their order counts) plus half a step per emotion class index: every
    layer passes g on, and action k's Q-value is k * g - (k^2 + k) / 2 * step."""
    network = build_network(True, 4).eval()
    with torch.no_grad():
        for parameter in network.parameters():
            parameter.zero_()
        first = network.features[0]
        weights = torch.arange(1.0, 9.0)[None, :, None, None].expand_as(first.weight)
        first.weight.copy_(weights / weights[0].sum())  # a weighted average of the 8 frames
        for conv in (network.features[4], network.features[8]):
            conv.weight.fill_(1.0 / conv.weight[0].numel())  # an average: brightness in, brightness out
        for batch_norm in (network.features[1], network.features[5], network.features[9]):
            batch_norm.weight.fill_(1.0)
        network.fc1[0].weight.fill_(1.0 / network.flat_size)
        network.fc2[0].weight[:, :256].fill_(1.0 / 256)
        frames = torch.full((1, 8, 198, 198), 1.0)  # the brightest input: 255 as uint8
        top = network.fc2(torch.cat((network.fc1(network.image_features(frames)), torch.zeros(1, 256)), 1))[0, 0]
        step = float(top) / 4  # thresholds at 1/4, 2/4 and 3/4 of the brightest
        network.linear[0].weight.copy_(torch.arange(4.0).expand(256, 4))  # emotion class e -> e on every unit
        network.fc2[0].weight[:, 256:].fill_(step / 2 / 256)
        network.classifier[0].weight.copy_(torch.arange(4.0)[:, None].expand(4, 128) / 128)
        network.classifier[0].bias.copy_(-torch.tensor([0.0, 1.0, 3.0, 6.0]) * step)
    folder.mkdir(parents=True)
    save_checkpoint(folder / CHECKPOINT_NAME, model_state=network.state_dict(), meta=network_meta(True, 4),
                    config=build_config("fast").raw)
    return folder


@pytest.fixture
def study(tmp_path: Path) -> Path:
    run = brightness_run(tmp_path / "bright")
    export_study([mixed_bag(tmp_path / "bag", per_cell=1)], tmp_path / "study", n=16, seed=1, runs=[run],
                 progress=False)
    return tmp_path / "study"


def test_an_added_run_chooses_on_the_frames_the_referees_saw_what_the_export_recorded(study: Path, tmp_path: Path,
                                                                                      capsys) -> None:
    before = json.loads((study / "manifest.json").read_text())
    client = create_app(study).test_client()  # a referee who accepts every shown action
    assert client.post("/api/referees", json={"name": "alice"}).status_code == 200
    for scenario in before["scenarios"]:
        answer = {"referee": "alice", "scenario": scenario["id"], "acceptable": True, "better": None}
        assert client.post("/api/answers", json=answer).status_code == 200
    answers = {path.name: path.read_bytes() for path in (study / "answers").iterdir()}
    assert main(["referee", "add-policy", str(study), str(tmp_path / "bright"), "--name", "again"]) == 0
    assert "policy again added" in capsys.readouterr().out
    after = json.loads((study / "manifest.json").read_text())
    assert after["policies"] == [*before["policies"], "again"]
    exported = [s["policies"]["bright"] for s in before["scenarios"]]
    assert len(set(exported)) >= 2  # the run's choice depends on the frames, so a misread frame would show
    assert [s["policies"]["again"] for s in after["scenarios"]] == exported
    for old, new in zip(before["scenarios"], after["scenarios"], strict=True):
        assert {k: v for k, v in new["policies"].items() if k != "again"} == old["policies"]
    assert after["policy_runs"]["again"] == str((tmp_path / "bright" / CHECKPOINT_NAME).resolve())
    assert {path.name: path.read_bytes() for path in (study / "answers").iterdir()} == answers
    # the default name is the run folder's, numbered because the export took it
    name, counts = add_policy(study, tmp_path / "bright")
    assert name == "bright-2" and sum(counts.values()) == 16
    assert main(["referee", "score", str(study)]) == 0
    scores = json.loads((study / "results" / "scores.json").read_text())["policies"]
    shown = [s["action"] for s in before["scenarios"]]  # alice's majority: the shown action
    expected = 100 * np.mean([a == b for a, b in zip(exported, shown, strict=True)])
    assert scores["again"]["exact_match"] == scores["bright-2"]["exact_match"] == pytest.approx(expected)


def test_frames_of_any_8_bit_image_file_read_as_the_agent_reads_a_camera(tmp_path: Path) -> None:
    rgb = np.random.default_rng(0).integers(0, 256, (240, 320, 3), np.uint8)
    camera = SimpleNamespace(encoding="rgb8", width=320, height=240, step=960, data=rgb.tobytes())
    cv2.imwrite(str(tmp_path / "colour.png"), rgb[:, :, ::-1])  # OpenCV writes BGR
    cv2.imwrite(str(tmp_path / "alpha.png"), np.dstack((rgb[:, :, ::-1], np.full((240, 320), 255, np.uint8))))
    cv2.imwrite(str(tmp_path / "grey.png"), rgb[:, :, 0])
    assert np.array_equal(read_frame(tmp_path / "colour.png"), image_to_gray(camera))
    assert np.array_equal(read_frame(tmp_path / "alpha.png"), image_to_gray(camera))
    assert np.array_equal(read_frame(tmp_path / "grey.png"), rgb[:, :, 0])
    cv2.imwrite(str(tmp_path / "deep.png"), rgb[:, :, 0].astype(np.uint16) * 256)
    with pytest.raises(StudyError, match="uint16 image"):
        read_frame(tmp_path / "deep.png")
    (tmp_path / "text.png").write_text("not a picture")
    with pytest.raises(StudyError, match="not an image OpenCV can read"):
        read_frame(tmp_path / "text.png")


def test_a_bad_name_emotion_or_frame_is_refused_and_the_study_left_as_it_was(study: Path, tmp_path: Path,
                                                                            capsys) -> None:
    manifest_text = (study / "manifest.json").read_text()
    assert main(["referee", "add-policy", str(study), str(tmp_path / "bright"), "--name", "recorded"]) == 2
    assert "already in the study" in capsys.readouterr().err
    manifest = json.loads(manifest_text)
    scenario = manifest["scenarios"][3]
    frames, emotion = scenario_state(study, scenario)
    values = [stamp // S % 250 for stamp in scenario["stamps_ns"]]  # the bag's frames: uniform, by stamp
    assert np.array_equal(frames, np.broadcast_to(np.array(values, np.uint8)[:, None, None], (8, 198, 198)))
    assert emotion.tolist() == [float(c == scenario["emotion"]) for c in ("no_face", "neutral", "positive",
                                                                          "negative")]
    with pytest.raises(StudyError, match="emotion 'joy' is not one of"):
        scenario_state(study, {**scenario, "emotion": "joy"})
    (study / scenario["frames"][5]).write_bytes(b"")  # a frame file emptied after the export
    assert main(["referee", "add-policy", str(study), str(tmp_path / "bright")]) == 2
    assert "not an image OpenCV can read" in capsys.readouterr().err
    assert (study / "manifest.json").read_text() == manifest_text
