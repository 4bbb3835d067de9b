"""A bag recorded before the typed topics (tests/data/bags/json_records, made by the recorder of
e5550bd: every record JSON in std_msgs/String) still trains offline and exports a referee study.

It was recorded by tests/data/bags/record-json-records.sh: the graph of that commit, an exploring
agent, stopped after 6 steps (6 transitions, 1,373 camera images, 1.2 MB).
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from socialdqn_agent.cli import main as socialdqn
from socialdqn_common.reward import RewardTable
from socialdqn_data.dataset import BagSource, load_steps

BAG = Path(__file__).resolve().parent / "data" / "bags" / "json_records"


def test_the_bag_is_what_the_old_recorder_wrote() -> None:
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in yaml.safe_load(
        (BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["topics_with_message_count"]}
    assert topics["/socialdqn/step"] == topics["/pepper/action_status"] == "std_msgs/msg/String"
    assert topics["/hri_perception/frame_signals"] == "std_msgs/msg/String"


def test_every_transition_is_used_with_its_json_signals_and_statuses() -> None:
    steps, frames, report = load_steps([BAG], 4, RewardTable(), progress=False)
    assert (report.records, report.used, dict(report.dropped), report.without_status) == (6, 6, {}, 0)
    assert report.reward_differs == 0 and sum(report.actions.values()) == 6
    assert all(frames[stamp].shape == (198, 198) for step in steps for stamp in (*step.state, *step.next_state))


def test_its_frames_are_the_simulators_of_a_style_it_did_not_record() -> None:
    """Its ground truth predates camera_style and face_labels: a simulated session, style unknown."""
    steps, _, report = load_steps([BAG], 4, RewardTable(), progress=False)
    counts = yaml.safe_load((BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    truths = next(t["message_count"] for t in counts["topics_with_message_count"]
                  if t["topic_metadata"]["name"] == "/sim/ground_truth")
    # its six steps make one chain, each step's next state the following step's state: 7 states of 8 frames
    assert len(steps) == 6 and all(a.next_state == b.state for a, b in zip(steps, steps[1:], strict=False))
    assert report.sources == [BagSource(str(BAG), "simulator", {"unrecorded": truths}, {"unrecorded": truths},
                                        {"320x240": 7 * 8}, 1.0, 6)]  # its states' frames 1 s apart, as recorded


def test_train_offline_and_referee_export_read_it(tmp_path: Path, capsys) -> None:
    runs = tmp_path / "runs"
    code = socialdqn(["train-offline", "--bags", str(BAG), "--updates", "2", "--set", "learner.batch_size=4",
                      "--runs-dir", str(runs), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert (runs / "latest" / "checkpoint.pt").is_file()
    sources = yaml.safe_load((runs / "latest" / "config.yaml").read_text())["bag_sources"]
    assert [(s["bag"], s["world"], list(s["camera_styles"])) for s in sources] == [
        (str(BAG), "simulator", ["unrecorded"])]
    study = tmp_path / "study"
    code = socialdqn(["referee", "export", "--bags", str(BAG), "--n", "4", "--out", str(study), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert len(json.loads((study / "manifest.json").read_text())["scenarios"]) == 4
