"""train-offline --init: fine-tuning starts from exactly a trained run's weights, recorded; misfits refused."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch
import yaml
from bagfactory import chain, write_bag
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint, network_meta, save_checkpoint
from socialdqn_agent.cli import main
from socialdqn_agent.config import TrainConfig, build_config, learner_config
from socialdqn_agent.face_labels import LearnedFrom
from socialdqn_agent.learner import DQNLearner
from socialdqn_agent.offline import initial_learner, load_init
from socialdqn_agent.runs import CONFIG_NAME, read_metrics


def source_run(folder: Path, social: bool = True, emotions: int = 4, overrides: list[str] | None = None
               ) -> tuple[Path, dict[str, torch.Tensor]]:
    """A run folder whose checkpoint's target network differs from its online one, as after training."""
    torch.manual_seed(7)
    learner = DQNLearner(learner_config(), social, emotions, device="cpu")
    with torch.no_grad():
        for parameter in learner.target.parameters():
            parameter.add_(0.5)
    folder.mkdir()
    save_checkpoint(folder / CHECKPOINT_NAME, model_state=learner.online.state_dict(),
                    meta=network_meta(social, emotions), learner=learner.state_dict(),
                    train_state={"episode": 1}, config=build_config("fast", overrides).raw)
    online = {k: v.clone() for k, v in learner.online.state_dict().items()}
    assert not torch.equal(learner.target.state_dict()["features.0.weight"], online["features.0.weight"])
    return folder, online


def expected_record(folder: Path) -> dict[str, str]:
    path = (folder / CHECKPOINT_NAME).resolve()
    return {"checkpoint": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def test_both_networks_start_from_the_source_online_weights_and_the_optimizer_fresh(tmp_path: Path) -> None:
    folder, online = source_run(tmp_path / "source")
    config = build_config("fast")
    init = load_init(folder, config)
    assert init.record == expected_record(folder)
    assert load_init(folder / CHECKPOINT_NAME, config).record == init.record  # a file works as well as a folder
    learner = initial_learner(config, init)
    for network in (learner.online, learner.target):
        state = network.state_dict()
        assert state.keys() == online.keys()
        for key, value in online.items():
            assert torch.equal(state[key].cpu(), value), key
    assert learner.optimizer.state_dict()["state"] == {} and learner.learn_calls == 0
    assert learner.optimizer.param_groups[0]["lr"] == config.learner.lr


def test_the_init_carries_where_its_source_learned_its_face_labels(tmp_path: Path) -> None:
    """A fine-tuning run's env is its own preset's, so only the source's config says what it learned from."""
    folder, _ = source_run(tmp_path / "source", overrides=["env.face_labels=recall", "env.face_recall_camera=qvga"])
    assert load_init(folder, build_config("fast")).learned_from == LearnedFrom(("recall", "qvga"))


def test_a_fine_tuning_run_records_its_init_and_trains_from_it(tmp_path: Path, capsys) -> None:
    folder, online = source_run(tmp_path / "source")
    bag = write_bag(tmp_path / "bag", chain(steps=3))
    runs = tmp_path / "runs"
    # learning rate 0: Adam leaves every parameter where it started, so the saved ones are the start
    code = main(["train-offline", "--init", str(folder), "--bags", str(bag), "--updates", "1",
                 "--set", "learner.batch_size=2", "--set", "learner.lr=0", "--runs-dir", str(runs), "--no-progress"])
    output = capsys.readouterr()
    assert code == 0, output.err
    # one update of a batch of 2 from the chain's 3 transitions
    assert "1 updates of 2 draw each transition about 0.7 times" in output.out
    run = runs / "latest"
    assert read_metrics(run)["offline"]["draws_per_transition"] == 0.67
    record = expected_record(folder)
    assert yaml.safe_load((run / CONFIG_NAME).read_text())["init"] == record
    data = load_checkpoint(run)
    assert data["train_state"]["init"] == record and data["train_state"]["updates"] == 1
    assert data["config"]["init"] == record
    assert TrainConfig.from_dict(data["config"]).social  # evaluate reads the config back, init and all
    parameters = [name for name, _ in DQNLearner(learner_config(), device="cpu").online.named_parameters()]
    for name in parameters:
        assert torch.equal(data["model"][name], online[name]), name
        assert torch.equal(data["learner"]["target"][name], online[name]), name  # the source's target differs
    assert sha256_of(folder) == record["sha256"]  # the source is left as it was


def sha256_of(folder: Path) -> str:
    return hashlib.sha256((folder / CHECKPOINT_NAME).read_bytes()).hexdigest()


@pytest.mark.parametrize(("social", "emotions", "flags", "message"), [
    (False, 4, [], "is an image-only (--no-social) network, but this run trains a social one"),
    (True, 4, ["--no-social"], "is a social network, but this run trains an image-only (--no-social) one"),
    (True, 8, [], "was trained with 8 emotion classes, this run has 4: --set env.num_emotion_classes=8"),
])
def test_a_network_that_does_not_fit_is_refused_before_a_run_folder_exists(
        tmp_path: Path, capsys, social: bool, emotions: int, flags: list[str], message: str) -> None:
    folder, _ = source_run(tmp_path / "source", social, emotions)
    runs = tmp_path / "runs"
    code = main(["train-offline", "--init", str(folder), "--bags", str(tmp_path / "no-bag"), *flags,
                 "--runs-dir", str(runs), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("socialdqn train-offline: error: --init ") and message in err
    assert err.count("\n") == 1 and not runs.exists()


def test_a_missing_checkpoint_is_refused(tmp_path: Path, capsys) -> None:
    code = main(["train-offline", "--init", str(tmp_path), "--bags", str(tmp_path), "--runs-dir",
                 str(tmp_path / "runs")])
    assert code == 2 and f"no checkpoint at {tmp_path / CHECKPOINT_NAME}" in capsys.readouterr().err


def test_too_few_usable_transitions_are_refused_with_why_the_others_were_dropped(tmp_path: Path, capsys) -> None:
    bag = write_bag(tmp_path / "bag", chain(steps=3), skip_frames={0})  # the first state's first frame
    code = main(["train-offline", "--bags", str(bag), "--updates", "1", "--set", "learner.batch_size=4",
                 "--runs-dir", str(tmp_path / "runs"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "only 2 usable transitions; need at least a batch (4)" in err
    assert "2 of 3 transitions from 1 bag(s) in 1 episode chains" in err  # it said "in 0"
    assert "dropped: 1 camera frame missing" in err and "bag: no simulator ground truth" in err
    assert not (tmp_path / "runs" / "latest").exists()  # no checkpoint to point at


def test_a_failed_run_leaves_latest_at_the_last_trained_one(tmp_path: Path, capsys) -> None:
    """latest is what the README's agent command and a retried --init read: a typo in --bags must not
    repoint it at a run folder without a checkpoint."""
    bag = write_bag(tmp_path / "bag", chain(steps=6))
    runs = tmp_path / "runs"
    flags = ["--updates", "1", "--set", "learner.batch_size=4", "--runs-dir", str(runs), "--no-progress"]
    assert main(["train-offline", "--bags", str(bag), *flags]) == 0
    trained = (runs / "latest").resolve()
    assert (trained / CHECKPOINT_NAME).is_file()
    assert main(["train-offline", "--bags", str(tmp_path / "bgs"), *flags]) == 2
    assert "not a bag folder" in capsys.readouterr().err
    assert (runs / "latest").resolve() == trained


def test_evaluating_a_fine_tuned_run_in_the_style_of_its_bags_says_it_is_in_domain(tmp_path: Path, capsys) -> None:
    """Its env is the fast preset's (randomized); its bags are the simulator's held-out frames, so its
    held-out return is no measure of transfer and no share kept is claimed for it."""
    folder, _ = source_run(tmp_path / "source")
    bag = write_bag(tmp_path / "bag", chain(steps=3), truth_style="heldout")
    runs = tmp_path / "runs"
    code = main(["train-offline", "--init", str(folder), "--bags", str(bag), "--updates", "1",
                 "--set", "learner.batch_size=2", "--runs-dir", str(runs), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    run = runs / "latest"
    config = yaml.safe_load((run / CONFIG_NAME).read_text())
    assert config["env"]["camera_style"] == "randomized"
    assert config["bag_sources"] == [{"bag": str(bag.resolve()), "world": "simulator", "camera_styles": {"heldout": 32},
                                      "face_labels": {"distance": 32}, "image_sizes": {"320x240": 32},
                                      "frame_interval_s": 1.0, "steps": 3}]
    # the source learned in the simulator with the fast preset's labels (none named: the distance cut), then
    # this run on one simulated bag labelled by distance (whatever its images' size: no camera counted)
    assert config["learned_from"] == {"simulator": {"face_labels": "distance", "face_recall_camera": "vga"},
                                      "bags": {"distance": 1}, "cameras": {}}
    # fine-tuned again from that run, on a bag without ground truth (a robot's at 640x480): the history goes on
    robot_bag = write_bag(tmp_path / "robot_bag", chain(steps=3), image_size=(640, 480))  # no ground truth
    code = main(["train-offline", "--init", str(run.resolve()), "--bags", str(robot_bag), "--updates", "1",
                 "--set", "learner.batch_size=2", "--runs-dir", str(tmp_path / "again"), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert yaml.safe_load((tmp_path / "again" / "latest" / CONFIG_NAME).read_text())["learned_from"] == {
        "simulator": {"face_labels": "distance", "face_recall_camera": "vga"}, "bags": {"distance": 1, "perception": 1},
        "cameras": {"640x480": 1}}
    capsys.readouterr()
    capsys.readouterr()

    def evaluate(style: str) -> str:
        code = main(["evaluate", str(run), "--style", style, "--runs", "1", "--steps", "3", "--policy", "greedy",
                     "--no-progress"])
        output = capsys.readouterr()
        assert code == 0, output.err
        return output.out

    held_out = evaluate("heldout")
    assert f"note: trained on 1 bag(s) recorded in the heldout style ({bag.resolve()}): this return is in-domain" \
        in held_out
    assert "share kept" not in held_out and "keeps" not in held_out
    flat = evaluate("flat")  # not its bags' style: a transfer measurement, whose share kept needs both styles
    assert "note: trained on" not in flat and "share kept: needs greedy and random results" in flat


def test_bags_of_another_frame_spacing_are_refused_unless_the_run_acts_at_it(tmp_path: Path, capsys) -> None:
    """A robot recorded with the agent's frame_interval_s 0.125: a network trained on those states must not
    be driven with 1 s ones, which the agent would do from a config that says 1 s."""
    from bagfactory import step_record
    from socialdqn_agent.agent_node import ActingConfig
    from socialdqn_common.records import StateRecord

    def eighth(first: int) -> StateRecord:  # 8 frames 0.125 s apart from second ``first``
        return StateRecord(stamps_ns=[first * 10**9 + k * 125_000_000 for k in range(8)], labels=["happiness"] * 8,
                           emotion=2)

    bag = write_bag(tmp_path / "fast-frames", [step_record(1, k + 1, 12 * k, state=eighth(12 * k),
                                                           next_state=eighth(12 * k + 12)) for k in range(6)])
    runs = tmp_path / "runs"
    flags = ["--bags", str(bag), "--updates", "1", "--set", "learner.batch_size=4", "--runs-dir", str(runs),
             "--no-progress"]
    assert main(["train-offline", *flags]) == 2
    err = capsys.readouterr().err
    assert "fast-frames: its states' frames are 0.125 s apart, but env.frame_interval_s is 1 s" in err
    assert main(["train-offline", *flags, "--set", "env.frame_interval_s=0.125"]) == 0
    config = yaml.safe_load((runs / "latest" / CONFIG_NAME).read_text())
    assert config["bag_sources"][0]["frame_interval_s"] == 0.125
    assert ActingConfig.from_mapping(config).frame_interval_s == 0.125  # what the agent acts at
    assert main(["train-offline", "--init", str(runs / "latest"), "--bags", str(bag), "--runs-dir",
                 str(tmp_path / "again")]) == 2
    assert "learned from frames 0.125 s apart, this run's env.frame_interval_s is 1 s" in capsys.readouterr().err


def test_a_bag_whose_steps_were_all_dropped_is_not_what_the_run_learned_from(tmp_path: Path) -> None:
    """A robot's bag beside a simulated one, its camera frames all missing: the run learned nothing from
    it, so learned_from (which the agent's startup note reads) must not count it."""
    simulated = write_bag(tmp_path / "sim", chain(steps=6), truth_style="randomized")
    robot_records = chain(episode=2, steps=3)
    missing = {s for r in robot_records for s in (*r.state.stamps_ns, *r.next_state.stamps_ns)}
    robot = write_bag(tmp_path / "robot", robot_records, skip_frames=missing)
    runs = tmp_path / "runs"
    assert main(["train-offline", "--bags", str(simulated), str(robot), "--updates", "1", "--set",
                 "learner.batch_size=4", "--runs-dir", str(runs), "--no-progress"]) == 0
    config = yaml.safe_load((runs / "latest" / CONFIG_NAME).read_text())
    assert [source["steps"] for source in config["bag_sources"]] == [6, 0]
    assert config["learned_from"]["bags"] == {"distance": 1}  # the robot's bag (perception) not counted
