"""``socialdqn sweep`` on a real local Ray cluster of 1 CPU (bound to 127.0.0.1): two tiny runs, then a
killed sweep resumed, each run an ordinary, resumable run folder."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from socialdqn_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint
from socialdqn_agent.config import build_config
from socialdqn_agent.sweep import (
    RunSpec,
    SweepError,
    grid,
    load_or_write_manifest,
    parse_seeds,
    parse_vary,
    run_one,
    state,
)
from socialdqn_agent.train import start_run

BIN = Path(sys.executable).parent
TINY = ["replay.capacity=200", "replay.min_size=8", "learner.batch_size=4", "updates.interval=5", "env.max_steps=4",
        "checkpoint_every=2", "exploration.decay=40", "env.camera_style=flat", "evaluation.runs=1",
        "evaluation.steps=8"]
ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_DISABLE_IMPORT_WARNING": "1"}


def sweep(*args: object) -> subprocess.CompletedProcess:
    argv = [BIN / "socialdqn", "sweep", "--num-cpus", "1", "--no-progress", *map(str, args)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=400, env=ENV)


def log_rows(run_dir: Path) -> list[dict]:
    with open(run_dir / "train_log.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_grid_is_presets_by_axes_by_seeds_and_checked_before_anything_runs(tmp_path: Path) -> None:
    assert parse_seeds(["0-2", "7"]) == [0, 1, 2, 7]
    with pytest.raises(SweepError, match="distinct"):
        parse_seeds(["0-2", "2"])
    with pytest.raises(SweepError, match="KEY=VALUE1,VALUE2"):
        parse_vary(["social"])
    runs = grid({"presets": ["fast", "paper"], "seeds": [3, 4], "vary": ["social=true,false"], "set": [],
                 "episodes": 2})
    assert [run.name for run in runs] == [f"{preset}-social={value}/seed{seed}" for preset in ("fast", "paper")
                                          for value in ("true", "false") for seed in (3, 4)]
    for twice in ({"presets": ["fast", "fast"], "vary": []}, {"presets": ["fast"], "vary": ["social=true,true"]}):
        with pytest.raises(SweepError, match="two runs would share a folder"):
            grid({"seeds": [0], "set": [], "episodes": 2, **twice})
    with pytest.raises(SweepError, match=r"fast-learner\.loss=l1/seed0: .*loss must be mse or huber"):
        grid({"presets": ["fast"], "seeds": [0], "vary": ["learner.loss=l1"], "set": [], "episodes": None})
    spec = {"presets": ["fast"], "seeds": [0], "vary": [], "set": [], "episodes": 2}
    assert load_or_write_manifest(tmp_path, spec) == spec
    assert load_or_write_manifest(tmp_path, None) == spec  # resumed from the folder alone
    with pytest.raises(SweepError, match="holds another sweep"):
        load_or_write_manifest(tmp_path, {**spec, "seeds": [1]})


def test_a_sweep_on_ray_trains_evaluates_and_resumes_a_killed_one(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    # a run of this grid killed after its checkpoint at episode 2 of 4, as a killed sweep leaves it
    killed = out / "fast" / "seed1"
    killed.mkdir(parents=True)
    first = start_run(build_config("fast", TINY, episodes=4, seed=1), killed)
    first.config.episodes = 2
    first.train(progress=False)
    early = log_rows(killed)
    (killed / "metrics.json").write_text(json.dumps({"greedy": {"mean_return": 0.0}}))  # evaluated half-way
    assert state(killed) == "resume"  # still short of its 4 episodes
    overrides = [arg for item in TINY for arg in ("--set", item)]

    done = sweep("--out", out, "--seeds", "0-1", "--episodes", 4, *overrides)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 runs, 0 done, 2 to run (1 from a checkpoint)" in done.stdout
    assert "fast/seed0: greedy" in done.stdout and "(new," in done.stdout and "(resume," in done.stdout
    for seed in (0, 1):
        run_dir = out / "fast" / f"seed{seed}"
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
        assert (config["seed"], config["episodes"], config["env"]["camera_style"]) == (seed, 4, "flat")
        assert load_checkpoint(run_dir / CHECKPOINT_NAME)["train_state"]["episode"] == 4
        assert {"greedy", "random"} <= set(yaml.safe_load((run_dir / "metrics.json").read_text()))
    assert log_rows(killed)[:2] == early and len(log_rows(killed)) == 4  # continued, not restarted

    again = sweep("--out", out)  # the folder alone: nothing left to run
    assert again.returncode == 0, again.stderr
    assert "2 runs, 2 done, 0 to run" in again.stdout
    refused = sweep("--out", out, "--seeds", "5")
    assert refused.returncode == 2 and "holds another sweep" in refused.stderr


LISTENERS = """
import psutil, ray  # imported before start_ray, as a script of the user's might
from socialdqn_agent.sweep import start_ray
start_ray(None, 1)
ray.get(ray.remote(lambda: None).remote())  # a worker too
family = {p.pid for p in psutil.Process().children(recursive=True)} | {psutil.Process().pid}
print(sorted({c.laddr.ip for pid in family for c in psutil.Process(pid).net_connections("inet")
              if c.status == psutil.CONN_LISTEN}))
ray.shutdown()
"""


def test_the_local_cluster_listens_on_the_loopback_address_only() -> None:
    """Ray binds its servers to every interface unless told it is alone on the machine (start_ray)."""
    done = subprocess.run([sys.executable, "-c", LISTENERS], capture_output=True, text=True, timeout=120, env=ENV)
    assert done.returncode == 0, done.stderr
    addresses = eval(done.stdout.strip().splitlines()[-1])  # noqa: S307 - our own script's printed list
    assert addresses and set(addresses) <= {"127.0.0.1", "::ffff:127.0.0.1"}, addresses


def test_a_run_that_cannot_resume_comes_back_as_an_error_row_not_a_crashed_task(tmp_path: Path) -> None:
    """A killed run whose config was then edited to the held-out style, which no training may use."""
    spec = RunSpec(group="fast", seed=0, preset="fast", overrides=tuple(TINY), episodes=2)
    run_dir = tmp_path / spec.name
    run_dir.mkdir(parents=True)
    config = build_config("fast", TINY, episodes=1, seed=0, device="cpu")
    start_run(config, run_dir).train(progress=False)  # one episode of two: "resume"
    assert state(run_dir) == "resume"
    edited = yaml.safe_load((run_dir / "config.yaml").read_text())
    edited["env"]["camera_style"] = "heldout"
    (run_dir / "config.yaml").write_text(yaml.safe_dump(edited))
    row = run_one(str(tmp_path), spec, threads=1)
    assert row["run"] == spec.name and "heldout" in row["error"], row
    (run_dir / CHECKPOINT_NAME).write_bytes(b"not a checkpoint")  # evaluated, then its checkpoint damaged
    (run_dir / "metrics.json").write_text(json.dumps({"greedy": {"mean_return": 1.0}}))
    row = run_one(str(tmp_path), spec, threads=1)
    assert row["run"] == spec.name and "not a readable checkpoint" in row["error"], row
