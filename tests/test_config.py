"""Presets load from YAML, match the paper's hyper-parameters, and reject bad values with a reason."""

from __future__ import annotations

import pytest
from sim_human.config import SimConfig
from socialdqn_agent.config import TrainConfig, build_config
from socialdqn_agent.presets import ConfigError, preset_names


def test_both_presets_exist_and_validate() -> None:
    assert {"paper", "fast"} <= set(preset_names())
    for name in preset_names():
        build_config(name)


def test_paper_preset_is_the_reference_run() -> None:
    config = build_config("paper")
    learner = config.learner
    assert (learner.optimizer, learner.lr, learner.gamma, learner.batch_size, learner.loss) == (
        "adam", 2.5e-4, 0.99, 64, "mse")
    assert (learner.target_update, learner.tau, learner.double_dqn, learner.grad_clip) == ("soft", 1e-3, False, None)
    assert (config.replay.capacity, config.replay.min_size) == (50_000, 300)
    assert (config.episodes, config.env.max_steps) == (15_000, 25)
    assert (config.updates.every, config.updates.count) == ("episode", 1)
    rewards = config.rewards
    assert (rewards.hs_success, rewards.hs_fail, rewards.eg_success, rewards.eg_fail, rewards.ep_fail) == (
        1.0, -0.2, 0.0, -0.1, -1.0)
    eps = config.exploration
    assert eps.epsilon(0, 0) == 1.0
    assert eps.epsilon(2994, 0) > 0.05 and eps.epsilon(2995, 0) == pytest.approx(0.05, abs=1e-4)


def test_overrides_and_explicit_flags() -> None:
    config = build_config("paper", ["learner.lr=1e-4", "env.num_emotion_classes=8", "replay.storage=ram"],
                          episodes=10, social=False)
    assert config.learner.lr == 1e-4 and config.env.num_emotion_classes == 8
    assert config.replay.storage == "ram" and config.episodes == 10 and config.social is False


@pytest.mark.parametrize(
    "override, message",
    [
        ("learner.lrr=1", "unknown learner option"),
        ("env.walk_speed=2", "unknown simulator option"),
        ("rewards.bonus=1", "unknown reward option"),
        ("learner.loss=l1", "loss"),
        ("env.num_emotion_classes=3", "num_emotion_classes"),
        ("replay.min_size=1", "min_size"),
        ("nonsense", "section.key=value"),
        ("learner.batch_size=1.5", "batch_size must be int"),
        ("learner.double_dqn=maybe", "double_dqn must be bool"),
        ("extra=1", "unknown top-level"),
        ("social=nope", "config.social must be bool"),  # bool("nope") trained the social network
        ("social=1", "config.social must be bool"),
        ("episodes=2.9", "config.episodes must be int"),
        ("seed=1.5", "config.seed must be int"),
        ("checkpoint_every=0", "checkpoint_every and env.max_steps must be >= 1"),  # ZeroDivisionError later
        ("env.max_steps=0", "checkpoint_every and env.max_steps must be >= 1"),
        ("exploration.decay=0", "exploration.decay must be in"),
        ("exploration.decay=1.5", "exploration.decay must be in"),  # epsilon grows past 1 per episode
        ("learner.lr=nan", "learner.lr must be float, not 'nan'"),
        ("env.frame_interval_s=0", "frame_interval_s must be > 0"),  # the spacing checks divided by it
        ("rewards.hs_success=inf", "reward.hs_success must be float, not 'inf'"),
    ],
)
def test_bad_values_fail_with_a_reason(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build_config("paper", [override])


def test_unknown_preset() -> None:
    with pytest.raises(ConfigError, match="unknown preset"):
        build_config("nope")


def test_a_preset_file_that_cannot_be_read_is_a_config_error(tmp_path) -> None:
    """The CLI and the agent node show a ConfigError as one line; these were tracebacks."""
    (tmp_path / "broken.yaml").write_text("learner: [1, 2\n")
    for path, reason in ((tmp_path / "missing.yaml", "No such file"), (tmp_path / "broken.yaml", "cannot read")):
        with pytest.raises(ConfigError, match=reason):
            build_config(str(path))
    with pytest.raises(ConfigError, match="the value is not YAML"):
        build_config("fast", ["learner.lr=[1"])


def test_a_run_config_that_names_no_world_is_from_before_the_calibration() -> None:
    """Run folders written before 2026-12-16 hold no room_scale or idle_action_rule: they evaluate and
    resume in the 20 x 12 m hall with the old rule; the presets name the calibrated world."""
    old = TrainConfig.from_dict({"preset": "fast", "env": {"max_steps": 25}})
    assert (old.env.room_scale, old.env.idle_action_rule) == (1.0, "robot_last")
    for preset in preset_names():
        config = build_config(preset)
        assert (config.env.room_scale, config.env.idle_action_rule) == (0.5, "reacted")
        assert config.raw["env"]["room_scale"] == 0.5  # written into the run's config.yaml
    assert build_config("fast", ["env.room_scale=1.0"]).env.room_scale == 1.0
    named_one = TrainConfig.from_dict({"env": {"room_scale": 1.0}})  # names the world: the rest is today's
    assert (named_one.env.room_scale, named_one.env.idle_action_rule) == (1.0, "reacted")
    assert SimConfig().room_scale == 0.5 and SimConfig().idle_action_rule == "reacted"  # the live node's world


def test_every_preset_names_every_hyper_parameter() -> None:
    """The presets are the only defaults: none may lean on another file for a learning value."""
    from dataclasses import fields

    from socialdqn_agent.presets import FILLED_KEYS, FILLED_SECTIONS, load_preset

    for name in preset_names():
        preset, config = load_preset(name), build_config(name)
        assert set(FILLED_KEYS) <= set(preset), name
        for section in FILLED_SECTIONS:
            assert set(preset[section]) == {f.name for f in fields(getattr(config, section))}, (name, section)


def test_a_key_a_config_leaves_out_takes_the_paper_presets_value() -> None:
    """A custom YAML names what it changes; a run from before learner.precision existed reads fp32."""
    custom = TrainConfig.from_dict({"learner": {"batch_size": 16}, "replay": {"min_size": 100}})
    assert (custom.learner.batch_size, custom.learner.lr, custom.learner.loss, custom.learner.precision) == (
        16, 2.5e-4, "mse", "fp32")
    assert (custom.replay.min_size, custom.replay.capacity, custom.episodes, custom.checkpoint_every) == (
        100, 50_000, 15_000, 250)
    assert custom.raw["learner"]["lr"] == 2.5e-4 and custom.raw["episodes"] == 15_000  # what config.yaml records
    assert custom.preset == "custom"
    old_fast = TrainConfig.from_dict({"preset": "fast", "learner": {"batch_size": 32, "loss": "huber"},
                                      "episodes": 500})
    assert (old_fast.learner.augment, old_fast.learner.precision, old_fast.episodes) == ("none", "fp32", 500)


def test_a_section_that_is_not_a_mapping_is_refused() -> None:
    with pytest.raises(ConfigError, match="section 'learner' must be a mapping"):
        TrainConfig.from_dict({"learner": [1, 2]})


def test_what_a_run_records_about_itself_cannot_be_set_by_an_override() -> None:
    """Say, --set learned_from.bags.perception=1 would silence the agent's note on a simulator-trained run."""
    for key in ("learned_from.bags.perception=1", "init.sha256=0", "git_commit=abc", "bags=[/b]"):
        with pytest.raises(ConfigError, match="recorded by the run itself"):
            build_config("fast", [key])


def test_top_level_values_are_recorded_as_typed_and_big_integers_exactly() -> None:
    config = build_config("fast", ["social=false", "seed=9007199254740993"])  # 2**53 + 1
    assert config.social is False and config.raw["social"] is False
    assert config.seed == config.raw["seed"] == 2**53 + 1


def test_a_custom_preset_that_names_part_of_env_trains_in_the_calibrated_world(tmp_path) -> None:
    """A new config's env takes what it leaves out from the paper preset: a custom YAML naming only its
    camera style was trained in the pre-calibration hall, and the agent node could not read its classes."""
    import yaml

    custom = tmp_path / "mine.yaml"
    custom.write_text(yaml.safe_dump({"preset": "mine", "env": {"camera_style": "flat"}}))
    config = build_config(str(custom))
    assert (config.env.room_scale, config.env.idle_action_rule, config.env.camera_style) == (0.5, "reacted", "flat")
    assert {key: config.raw["env"][key] for key in ("max_steps", "num_emotion_classes")} == {
        "max_steps": 25, "num_emotion_classes": 4}
    from socialdqn_agent.agent_node import ActingConfig
    from socialdqn_agent.presets import load_new_config

    acting = ActingConfig.from_mapping(load_new_config(str(custom)))  # the agent node without a checkpoint
    assert (acting.num_emotion_classes, acting.max_steps, acting.social) == (4, 25, True)
