"""socialdqn aggregate: grouping of run folders by config, rliable mean/IQM with bootstrap CIs, outputs, errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from socialdqn_agent.aggregate import AggregateError, aggregate, format_table
from socialdqn_agent.cli import main as socialdqn
from socialdqn_agent.presets import load_preset

LOG_HEADER = ["episode", "steps", "return", "emotion_group", "epsilon", "global_step", "updates", "loss", "n_wait",
              "n_look", "n_wave", "n_handshake", "handshake_success", "handshake_fail", "wave_success", "wave_fail",
              "terminated", "wall_s"]


def make_run(root: Path, name: str, seed: int, greedy: float | None, *, random: float | None = None,
             returns: list[float] | None = None, by_emotion: dict | None = None, **changes) -> Path:
    """A run folder as train + evaluate leave it; ``changes`` are top-level or ``section__key`` config values."""
    run = root / name
    run.mkdir(parents=True)
    config = load_preset("fast")
    config.update(seed=seed, git_commit=f"commit{seed}", device="cpu")
    for key, value in changes.items():
        section, _, sub = key.partition("__")
        if sub:
            config[section][sub] = value
        else:
            config[key] = value
    (run / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    evaluation = {}
    if greedy is not None:
        evaluation["greedy"] = {"mean_return": greedy, "std_return": 0.5, "returns": [greedy] * 5,
                                "handshake_success": 3}
        if by_emotion is not None:
            evaluation["greedy"]["by_emotion"] = by_emotion
    if random is not None:
        evaluation["random"] = {"mean_return": random, "std_return": 1.0, "returns": [random] * 5}
    (run / "metrics.json").write_text(json.dumps(evaluation))
    if returns is not None:
        with open(run / "train_log.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, LOG_HEADER)
            writer.writeheader()
            for episode, value in enumerate(returns, 1):
                writer.writerow({**dict.fromkeys(LOG_HEADER, 0), "episode": episode, "return": value,
                                 "emotion_group": "neutral"})
    return run


def make_group(root: Path, prefix: str, scores: list[float], **changes) -> list[Path]:
    return [make_run(root, f"{prefix}{seed}", seed, score, **changes) for seed, score in enumerate(scores)]


def test_mean_and_iqm_of_eight_seeds(tmp_path: Path) -> None:
    scores = [1, 2, 3, 4, 5, 6, 7, 100]
    result = aggregate(make_group(tmp_path, "s", scores), reps=500)
    (group,) = result["groups"]
    assert group["n"] == 8 and group["seeds"] == list(range(8))
    assert group["mean"]["point"] == pytest.approx(16.0)
    assert group["iqm"]["point"] == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    for stat in ("mean", "iqm"):
        low, high = group[stat]["ci"]
        assert 1 <= low <= group[stat]["point"] <= high <= 100
        assert low < high
    assert group["mean"]["ci"][1] > group["iqm"]["ci"][1]  # the outlier drives the mean, not the IQM
    assert result["comparison"] is None


def test_identical_scores_give_a_point_interval(tmp_path: Path) -> None:
    (group,) = aggregate(make_group(tmp_path, "s", [3.0, 3.0, 3.0, 3.0]), reps=200)["groups"]
    for stat in ("mean", "iqm"):
        assert group[stat]["point"] == 3.0
        assert group[stat]["ci"] == [3.0, 3.0]


def test_bootstrap_seed_fixes_the_intervals(tmp_path: Path) -> None:
    runs = make_group(tmp_path, "s", [1, 2, 3, 4, 5, 6, 7, 100])
    first, again, other = (aggregate(runs, seed=s, reps=300)["groups"][0] for s in (3, 3, 4))
    assert first["mean"]["ci"] == again["mean"]["ci"] and first["iqm"]["ci"] == again["iqm"]["ci"]
    assert (first["mean"]["ci"], first["iqm"]["ci"]) != (other["mean"]["ci"], other["iqm"]["ci"])


def test_bootstrap_leaves_numpy_global_random_state_alone(tmp_path: Path) -> None:
    runs = make_group(tmp_path, "s", [1, 2, 3, 4])
    np.random.seed(11)
    expected = np.random.rand()
    np.random.seed(11)
    aggregate(runs, seed=5, reps=200)
    assert np.random.rand() == expected


def test_random_policy_mean(tmp_path: Path) -> None:
    runs = [make_run(tmp_path, "a", 0, 1.0, random=-1.0), make_run(tmp_path, "b", 1, 2.0, random=-3.0),
            make_run(tmp_path, "c", 2, 3.0)]
    (group,) = aggregate(runs, reps=200)["groups"]
    assert group["random_mean"] == pytest.approx(-2.0)
    assert group["random_runs"] == 2


def test_seed_commit_and_device_do_not_split_a_group_social_does(tmp_path: Path) -> None:
    social = [make_run(tmp_path, "a", 0, 1.0), make_run(tmp_path, "b", 1, 2.0, device="cuda", git_commit="x"),
              make_run(tmp_path, "c", 2, 3.0, git_commit=None)]
    (alone,) = aggregate(social, reps=200)["groups"]
    assert alone["n"] == 3 and alone["label"] == "fast"
    ablation = make_group(tmp_path, "n", [0.0, 0.5], social=False)
    groups = aggregate([*social, *ablation], reps=200)["groups"]
    assert [g["label"] for g in groups] == ["fast social=True", "fast social=False"]
    assert [g["n"] for g in groups] == [3, 2]
    assert groups[1]["differs"] == {"social": False}


def test_nested_config_keys_label_groups(tmp_path: Path) -> None:
    runs = [*make_group(tmp_path, "f", [1.0, 2.0], env__camera_style="flat"),
            *make_group(tmp_path, "r", [1.0, 2.0], env__camera_style="randomized", learner__lr=1e-4)]
    labels = [g["label"] for g in aggregate(runs, reps=200)["groups"]]
    assert labels[0].startswith("fast ") and "env.camera_style=flat" in labels[0]
    assert "env.camera_style=randomized" in labels[1] and "learner.lr=0.0001" in labels[1]
    assert "learner.lr=0.00025" in labels[0]


def test_two_groups_far_apart_separate(tmp_path: Path) -> None:
    runs = [*make_group(tmp_path, "a", [10, 11, 12, 13]), *make_group(tmp_path, "b", [0, 1, 2, 3], social=False)]
    result = aggregate(runs, reps=300)
    assert result["comparison"] == "intervals separate"
    first, second = result["groups"]
    assert second["iqm"]["ci"][1] < first["iqm"]["ci"][0]


def test_two_equal_groups_overlap(tmp_path: Path) -> None:
    runs = [*make_group(tmp_path, "a", [1, 2, 3, 4]), *make_group(tmp_path, "b", [1, 2, 3, 4], social=False)]
    assert aggregate(runs, reps=300)["comparison"] == "intervals overlap"


def test_single_run_is_marked(tmp_path: Path) -> None:
    runs = [*make_group(tmp_path, "a", [1, 2, 3]), make_run(tmp_path, "b", 0, 7.0, social=False)]
    result = aggregate(runs, reps=200)
    lone = result["groups"][1]
    assert lone["n"] == 1 and lone["iqm"]["point"] == 7.0
    rows = {line.split(" | ")[0]: line for line in format_table(result).splitlines() if line.startswith("| fast")}
    assert "n=1" in rows["| fast social=False"] and "n=1" not in rows["| fast social=True"]
    assert result["comparison"].startswith("no comparison")


def test_a_symlinked_run_counts_once(tmp_path: Path) -> None:
    runs = make_group(tmp_path / "runs", "s", [1.0, 2.0, 3.0])
    (tmp_path / "runs" / "latest").symlink_to("s2")
    (group,) = aggregate([*runs, tmp_path / "runs" / "latest"], reps=200)["groups"]
    assert group["n"] == 3 and group["seeds"] == [0, 1, 2]


def test_same_config_and_seed_twice_is_refused(tmp_path: Path) -> None:
    runs = [make_run(tmp_path, "a", 4, 1.0), make_run(tmp_path, "b", 4, 2.0)]
    with pytest.raises(AggregateError, match=r"b.*seed 4"):
        aggregate(runs, reps=200)


def _no_config(run: Path) -> None:
    (run / "config.yaml").unlink()


def _bad_yaml(run: Path) -> None:
    (run / "config.yaml").write_text("seed: [1, 2\n")


def _bad_json(run: Path) -> None:
    (run / "metrics.json").write_text("{\"greedy\": ")


def _no_metrics(run: Path) -> None:
    (run / "metrics.json").unlink()


def _not_mapping(run: Path) -> None:
    (run / "config.yaml").write_text("- 1\n- 2\n")


@pytest.mark.parametrize(("spoil", "reason"), [
    (_no_config, "no config.yaml"), (_bad_yaml, "cannot read config.yaml"), (_bad_json, "cannot read metrics.json"),
    (_no_metrics, "socialdqn evaluate"), (_not_mapping, "not a mapping"),
])
def test_bad_run_folders_are_refused_by_name(tmp_path: Path, spoil, reason: str) -> None:
    good = make_run(tmp_path, "good", 0, 1.0)
    bad = make_run(tmp_path, "bad-run", 1, 2.0)
    spoil(bad)
    with pytest.raises(AggregateError, match=reason) as error:
        aggregate([good, bad], reps=200)
    assert str(bad) in str(error.value)


def test_missing_greedy_names_the_command(tmp_path: Path) -> None:
    bad = make_run(tmp_path, "bad-run", 1, None, random=0.5)
    with pytest.raises(AggregateError, match=f"socialdqn evaluate {bad}"):
        aggregate([bad], reps=200)


def test_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(AggregateError, match="no-such-run"):
        aggregate([tmp_path / "no-such-run"])


def test_learning_curve_smooths_cuts_and_takes_the_iqm(tmp_path: Path) -> None:
    ramp = [float(i) for i in range(120)]
    runs = [make_run(tmp_path, "a", 0, 1.0, returns=ramp), make_run(tmp_path, "b", 1, 1.0, returns=ramp[:100]),
            make_run(tmp_path, "c", 2, 1.0, returns=ramp)]
    (group,) = aggregate(runs, reps=200, window=10)["groups"]
    curve = group["curve"]
    assert curve["runs"] == 3
    assert curve["episodes"][0] == 1 and curve["episodes"][-1] == 100 and len(curve["episodes"]) == 50
    for episode, iqm, low, high in zip(curve["episodes"], curve["iqm"], curve["ci_low"], curve["ci_high"],
                                       strict=True):
        expected = (episode - 1) - 4.5 if episode >= 10 else (episode - 1) / 2  # trailing 10-episode mean
        assert iqm == pytest.approx(expected) and low == pytest.approx(expected) and high == pytest.approx(expected)


def test_learning_curve_band_is_the_iqm_over_seeds(tmp_path: Path) -> None:
    runs = [make_run(tmp_path, f"s{seed}", seed, 1.0, returns=[float(level)] * 60)
            for seed, level in enumerate([0, 2, 3, 100])]
    (group,) = aggregate(runs, reps=300, window=5)["groups"]
    curve = group["curve"]
    assert curve["iqm"] == pytest.approx([2.5] * len(curve["iqm"]))  # mean of the middle two seeds
    assert all(0 <= low <= 2.5 <= high <= 100 for low, high in zip(curve["ci_low"], curve["ci_high"], strict=True))
    assert any(low < high for low, high in zip(curve["ci_low"], curve["ci_high"], strict=True))


def test_cli_prints_the_table_and_writes_four_files(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = [*make_group(tmp_path, "a", [10, 11, 12], returns=[1.0, 2.0, 3.0] * 20),
            *make_group(tmp_path, "b", [0, 1, 2], social=False, returns=[0.0, 1.0] * 25),
            make_run(tmp_path, "c", 0, 4.0, env__camera_style="flat")]
    out = tmp_path / "summary"
    assert socialdqn(["aggregate", *map(str, runs), "--out", str(out), "--reps", "200", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    labels = ["fast env.camera_style=randomized social=True", "fast env.camera_style=randomized social=False",
              "fast env.camera_style=flat social=True"]
    table = (out / "aggregate.md").read_text()
    for label in labels:
        assert f"| {label} |" in printed and f"| {label} |" in table
    assert "n=1" in table.splitlines()[4]
    data = json.loads((out / "aggregate.json").read_text())
    assert [g["label"] for g in data["groups"]] == labels
    assert data["groups"][0]["mean"]["point"] == pytest.approx(11.0)
    assert data["reps"] == 200 and data["groups"][2]["curve"] is None
    for name in ("intervals.png", "curves.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["aggregate.json", "aggregate.md", "curves.png", "intervals.png"]


def test_cli_two_groups_say_whether_they_separate(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = [*make_group(tmp_path, "a", [10, 11, 12, 13]), *make_group(tmp_path, "b", [0, 1, 2, 3], social=False)]
    assert socialdqn(["aggregate", *map(str, runs), "--reps", "200", "--no-progress"]) == 0
    assert "intervals separate" in capsys.readouterr().out


def test_cli_error_exits_2_naming_the_folder(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = make_run(tmp_path, "unevaluated", 0, None)
    assert socialdqn(["aggregate", str(bad), "--no-progress"]) == 2
    assert f"socialdqn evaluate {bad}" in capsys.readouterr().err


def test_configs_read_as_training_reads_them_group_together(tmp_path: Path) -> None:
    """A run from before a field existed (no env.camera_style: the default, flat) and one naming the
    default, and an old-world run spelled by omission and one spelled out, each form one group."""
    named = make_run(tmp_path, "named", 0, 1.0, env__camera_style="flat", learner__augment="none")
    omitted = make_run(tmp_path, "omitted", 1, 2.0, learner__augment="none")
    config = yaml.safe_load((omitted / "config.yaml").read_text())
    del config["env"]["camera_style"]
    for key in ("room_scale", "idle_action_rule"):  # written before the calibration: the old world ...
        del config["env"][key]
    (omitted / "config.yaml").write_text(yaml.safe_dump(config))
    old = make_run(tmp_path, "old", 2, 3.0, env__camera_style="flat", learner__augment="none",  # ... spelled out
                   env__room_scale=1.0, env__idle_action_rule="robot_last")
    groups = aggregate([named, omitted, old], reps=100)["groups"]
    assert [g["n"] for g in groups] == [1, 2]  # the omitted run is of the old world, like "old"
    assert groups[1]["seeds"] == [1, 2]


def test_distilled_runs_group_by_teacher_style_and_distill_settings_not_teacher_file(tmp_path: Path) -> None:
    """Each student seed has its own teacher file, which does not split them; ``distill`` settings do, and
    only for distilled runs: a trained run records the section without using it."""
    trained = [make_run(tmp_path, "t0", 0, 1.0), make_run(tmp_path, "t1", 1, 2.0, distill__update_every=7)]
    old = yaml.safe_load((trained[0] / "config.yaml").read_text())
    del old["distill"]  # a run from before the section existed
    (tmp_path / "t2").mkdir()
    (tmp_path / "t2" / "config.yaml").write_text(yaml.safe_dump({**old, "seed": 2}))
    (tmp_path / "t2" / "metrics.json").write_text((trained[0] / "metrics.json").read_text())

    def teacher_of(seed: int) -> dict[str, str]:
        return {"checkpoint": f"/teachers/{seed}/checkpoint.pt", "sha256": f"{seed:064d}", "camera_style": "flat"}

    def student(name: str, seed: int, every: int) -> Path:
        return make_run(tmp_path, name, seed, 5.0 + seed, teacher=teacher_of(seed), distill__update_every=every)

    students = [student("s0", 0, 2), student("s1", 1, 2), student("q0", 0, 4)]
    groups = aggregate([*trained, tmp_path / "t2", *students], reps=100)["groups"]
    assert [(g["n"], g["seeds"]) for g in groups] == [(3, [0, 1, 2]), (2, [0, 1]), (1, [0])]
    assert [g["differs"].get("distill.update_every", "unset") for g in groups] == ["unset", 2, 4]
    assert [g["differs"].get("teacher.camera_style", "unset") for g in groups] == ["unset", "flat", "flat"]
    with pytest.raises(AggregateError, match="same teacher"):  # two students of teacher 0 are not two seeds
        aggregate([*students, make_run(tmp_path, "s9", 9, 1.0, teacher={**teacher_of(0)}, distill__update_every=2)],
                  reps=100)
    assert [g["label"] for g in groups] == ["fast distill=unset teacher=unset",
                                            "fast distill.update_every=2 teacher.camera_style=flat",
                                            "fast distill.update_every=4 teacher.camera_style=flat"]


def _classes(no_face: dict, positive: dict, hs_reward: float | None) -> dict:
    """by_emotion as evaluate writes it, two of the four classes used."""
    empty = {"actions": dict.fromkeys(("wait", "look", "wave", "handshake"), 0), "mean_reward": {}}
    return {"no_face": {"actions": no_face, "mean_reward": {}},
            "neutral": empty, "negative": empty,
            "positive": {"actions": positive, "mean_reward": {"handshake": hs_reward}}}


def test_the_greedy_policy_per_emotion_is_averaged_over_seeds(tmp_path: Path) -> None:
    # seed 0: 60 of 100 decisions without a face; its 20 positive handshakes average +0.52 = 60 % success
    # (0.6 * 1 + 0.4 * -0.2); seed 1: 40 of 100 without a face, 30 % success (+0.16)
    first = make_run(tmp_path, "a", 0, 5.0, by_emotion=_classes(
        {"wait": 30, "look": 30, "wave": 0, "handshake": 0}, {"wait": 0, "look": 10, "wave": 10, "handshake": 20},
        0.52))
    second = make_run(tmp_path, "b", 1, 6.0, by_emotion=_classes(
        {"wait": 40, "look": 0, "wave": 0, "handshake": 0}, {"wait": 0, "look": 30, "wave": 0, "handshake": 30},
        0.16))
    (group,) = aggregate([first, second], reps=200)["groups"]
    profile = group["by_emotion"]["classes"]
    assert list(profile) == ["no_face", "neutral", "positive", "negative"]
    assert profile["no_face"]["decisions"] == pytest.approx(0.5)
    assert profile["no_face"]["decisions_range"] == pytest.approx([0.4, 0.6])
    # wait (1/2 + 1) / 2, look (1/2 + 0) / 2
    assert profile["no_face"]["actions"] == pytest.approx({"wait": 0.75, "look": 0.25, "wave": 0, "handshake": 0})
    assert profile["positive"]["actions"] == pytest.approx({"wait": 0, "look": 0.375, "wave": 0.125,
                                                            "handshake": 0.5})
    assert profile["positive"]["handshake_success"] == pytest.approx(0.45)  # (60 % + 30 %) / 2
    assert profile["neutral"]["handshake_success"] is None and profile["neutral"]["actions"] == {}
    table = format_table(aggregate([first, second], reps=200))
    assert "| no_face | 50% (40%-60%) | wait 75% / look 25% / wave 0% / handshake 0% | - |" in table


def _held_out(run: Path, greedy: float, random: float, emotion_only: float) -> Path:
    results = {policy: {"mean_return": value, "std_return": 1.0, "returns": [value] * 5}
               for policy, value in (("greedy", greedy), ("random", random), ("emotion-only", emotion_only))}
    (run / "metrics-heldout.json").write_text(json.dumps(results))
    return run


def test_style_aggregates_the_other_styles_evaluation_and_the_share_kept(tmp_path: Path,
                                                                       capsys: pytest.CaptureFixture) -> None:
    # in-style advantages 30 and 20; held-out advantages 24 and 10: 80 % and 50 %, 17 / 25 = 68 % of the means
    runs = [_held_out(make_run(tmp_path, "s0", 0, 10.0, random=-20.0), 4.0, -20.0, 1.0),
            _held_out(make_run(tmp_path, "s1", 1, 0.0, random=-20.0), -10.0, -20.0, 3.0)]
    group, = aggregate(runs, style="heldout", reps=200)["groups"]
    assert group["greedy_returns"] == [4.0, -10.0]
    assert group["random_mean"] == -20.0 and group["emotion_only_mean"] == 2.0
    assert group["transfer"]["per_seed"] == pytest.approx([0.8, 0.5])
    assert group["transfer"]["of_means"] == pytest.approx(0.68)
    # a resample of the two seeds is s0 twice (24 / 30), s1 twice (10 / 20) or both (34 / 50), a quarter,
    # a quarter and half of the time: the 95 % interval runs from the one seed's share to the other's. Had
    # the two advantages been resampled apart, 10 / 30 and 24 / 20 would be in reach.
    assert group["transfer"]["of_means_ci"] == pytest.approx([0.5, 0.8])
    assert group["transfer"]["own_greedy_mean"] == pytest.approx(5.0)
    assert socialdqn(["aggregate", *map(str, runs), "--style", "heldout", "--reps", "200", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "evaluated in the heldout style" in printed
    assert "68% [50%, 80%] of the group means (per seed: 80%, 50%)" in printed
    assert "| -3.00 [-10.00, 4.00] | -3.00 [-10.00, 4.00] | -20.00 | 2.00 |" in printed


def test_style_of_the_trained_style_is_the_ordinary_aggregate(tmp_path: Path) -> None:
    runs = [_held_out(make_run(tmp_path, f"s{seed}", seed, 10.0 + seed, random=-20.0), 0.0, -20.0, 1.0)
            for seed in range(2)]
    group, = aggregate(runs, style="randomized", reps=200)["groups"]
    assert group["greedy_returns"] == [10.0, 11.0] and group["transfer"] is None


def test_style_without_an_in_style_advantage_keeps_no_share(tmp_path: Path) -> None:
    runs = [_held_out(make_run(tmp_path, "s0", 0, -25.0, random=-20.0), -19.0, -20.0, 0.0)]
    group, = aggregate(runs, style="heldout", reps=200)["groups"]
    assert group["transfer"]["per_seed"] == [None] and group["transfer"]["of_means"] is None
    assert group["transfer"]["of_means_ci"] is None
    assert "n/a (no in-style advantage)" in format_table(aggregate(runs, style="heldout", reps=200))


def test_the_share_kept_has_no_interval_from_one_seed_or_with_a_seed_that_has_nothing_to_keep(
        tmp_path: Path) -> None:
    one = [_held_out(make_run(tmp_path, "s0", 0, 10.0, random=-20.0), 4.0, -20.0, 1.0)]
    group, = aggregate(one, style="heldout", reps=200)["groups"]
    assert group["transfer"]["of_means"] == pytest.approx(0.8) and group["transfer"]["of_means_ci"] is None
    # in-style advantages 30 and -5: the means' share exists (24 + 1) / 25, but a resample of the second
    # seed alone has no in-style advantage to keep a share of
    both = [*one, _held_out(make_run(tmp_path, "s1", 1, -25.0, random=-20.0), -19.0, -20.0, 0.0)]
    group, = aggregate(both, style="heldout", reps=200)["groups"]
    assert group["transfer"]["of_means"] == pytest.approx(1.0) and group["transfer"]["of_means_ci"] is None
    assert "100% of the group means" in format_table(aggregate(both, style="heldout", reps=200))


def test_style_not_evaluated_names_the_command(tmp_path: Path) -> None:
    run = make_run(tmp_path, "s0", 0, 10.0, random=-20.0)
    with pytest.raises(AggregateError, match=f"socialdqn evaluate {run} --style heldout"):
        aggregate([run], style="heldout")


def test_style_without_random_takes_the_in_style_random(tmp_path: Path) -> None:
    run = make_run(tmp_path, "s0", 0, 10.0, random=-20.0)  # in-style advantage 30
    (run / "metrics-heldout.json").write_text(json.dumps({"greedy": {"mean_return": -8.0, "std_return": 1.0}}))
    group, = aggregate([run], style="heldout", reps=200)["groups"]
    assert group["random_mean"] == -20.0 and group["transfer"]["per_seed"] == pytest.approx([0.4])


def test_a_run_trained_on_bags_of_the_aggregated_style_keeps_no_share_of_a_transfer(tmp_path: Path) -> None:
    """Fine-tuned on held-out-style bags, its held-out return is in-domain: listed, but no share kept.
    (bag_sources alone do not split a group; in use, offline runs differ by their bags.)"""
    def offline(name: str, seed: int, style: str) -> Path:
        sources = [{"bag": "/b", "world": "simulator", "camera_styles": {style: 5}, "face_labels": {"distance": 5}}]
        return _held_out(make_run(tmp_path, name, seed, 10.0, random=-20.0, bag_sources=sources), 4.0, -20.0, 1.0)

    transfer = _held_out(make_run(tmp_path, "s1", 1, 10.0, random=-20.0), 4.0, -20.0, 1.0)
    group, = aggregate([offline("s0", 0, "heldout"), transfer], style="heldout", reps=200)["groups"]
    assert group["greedy_returns"] == [4.0, 4.0] and group["random_mean"] == -20.0
    assert group["transfer"]["per_seed"][0] is None and group["transfer"]["per_seed"][1] == pytest.approx(0.8)
    group, = aggregate([offline("s2", 2, "flat"), transfer], style="heldout", reps=200)["groups"]
    assert group["transfer"]["per_seed"] == pytest.approx([0.8, 0.8])  # bags of another style: a transfer


def test_where_runs_learned_their_face_labels_neither_splits_nor_labels_a_group(tmp_path: Path) -> None:
    """learned_from follows from init and bags: a seed recorded before it and one after stay one group, and
    groups set apart by their bags are told apart by those, not by learned_from."""
    init = {"checkpoint": "/r/c.pt", "sha256": "0" * 64}
    learned = {"simulator": {"face_labels": "distance", "face_recall_camera": "vga"}, "bags": {"perception": 1}}
    runs = [make_run(tmp_path, "before", 0, 4.0, random=-20.0, init=init, bags=["/b"]),
            make_run(tmp_path, "after", 1, 6.0, random=-20.0, init=init, bags=["/b"], learned_from=learned),
            make_run(tmp_path, "other", 2, 8.0, random=-20.0, init=init, bags=["/c"],
                     learned_from={**learned, "bags": {"distance": 1}})]
    groups = aggregate(runs, reps=200)["groups"]
    assert [group["greedy_returns"] for group in groups] == [[4.0, 6.0], [8.0]]
    assert all(set(group["differs"]) == {"bags"} for group in groups), [group["differs"] for group in groups]
