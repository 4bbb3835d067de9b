"""``socialdqn sweep``: a grid of presets x overrides x seeds as independent runs, in parallel on Ray.

Each run is an ordinary run folder, ``<out>/<group>/seed<N>/``, trained and then evaluated with the
paper's protocol (``metrics.json``), so ``socialdqn aggregate <out>/*/seed*`` reads the results. The
grid is written to ``<out>/sweep.yaml`` first; the same command (or ``socialdqn sweep --out DIR``
alone) run again skips finished runs, resumes those with a checkpoint exactly where it was taken,
and starts the rest afresh. ``ray.init()`` starts a local cluster on this machine's cores (bound to
127.0.0.1, no dashboard, no usage reports); ``--address`` joins an existing cluster instead, where
every node must see ``--out`` at the same absolute path (a shared file system) and have this package
installed.
"""

from __future__ import annotations

import argparse
import itertools
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from socialdqn_common.files import atomic_write_text
from tqdm import tqdm

from socialdqn_agent.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint, recorded_config
from socialdqn_agent.config import build_config
from socialdqn_agent.presets import ConfigError, preset_names
from socialdqn_agent.runs import METRICS_NAME, read_metrics

MANIFEST = "sweep.yaml"


class SweepError(ValueError):
    """A sweep that cannot start: a bad grid, or an output folder holding another sweep."""


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid: where it lives and the config overrides that make it."""

    group: str
    seed: int
    preset: str
    overrides: tuple[str, ...]
    episodes: int | None

    @property
    def name(self) -> str:
        """Also the run folder's path under the sweep folder."""
        return f"{self.group}/seed{self.seed}"


def parse_seeds(items: list[str]) -> list[int]:
    """``0 1 2`` or ``0-4`` (inclusive), in any mix; duplicates are refused."""
    seeds: list[int] = []
    for item in items:
        low, dash, high = item.partition("-")
        try:
            seeds += list(range(int(low), int(high) + 1)) if dash else [int(item)]
        except ValueError:
            raise SweepError(f"seeds: {item!r} is neither a number nor a range like 0-4") from None
    if len(set(seeds)) != len(seeds) or not seeds:
        raise SweepError(f"seeds must be distinct and at least one, not {seeds}")
    return seeds


def parse_vary(items: list[str]) -> list[tuple[str, list[str]]]:
    """``key=v1,v2`` per item: the grid's axes besides preset and seed."""
    axes = []
    for item in items:
        key, eq, values = item.partition("=")
        if not eq or not key or not values:
            raise SweepError(f"vary: {item!r} is not KEY=VALUE1,VALUE2")
        axes.append((key, values.split(",")))
    if len({key for key, _ in axes}) != len(axes):
        raise SweepError("vary: each key once")
    return axes


def grid(spec: dict[str, Any]) -> list[RunSpec]:
    """Every run of the manifest ``spec``; each is checked by building its config, before anything runs."""
    axes = parse_vary(spec["vary"])
    if len(set(spec["presets"])) != len(spec["presets"]) or any(len(set(v)) != len(v) for _, v in axes):
        raise SweepError("each preset and each value of a --vary axis once: two runs would share a folder")
    runs = []
    for preset in spec["presets"]:
        for values in itertools.product(*(vals for _, vals in axes)):
            assignments = [f"{key}={value}" for (key, _), value in zip(axes, values, strict=True)]
            name = Path(preset).stem if preset.endswith((".yaml", ".yml")) else preset
            group = "-".join([name, *assignments]).replace("/", "_")
            overrides = (*spec["set"], *assignments)
            for seed in parse_seeds([str(s) for s in spec["seeds"]]):
                run = RunSpec(group, seed, preset, overrides, spec["episodes"])
                try:
                    build_config(preset, list(overrides), episodes=run.episodes, seed=seed)
                except (ConfigError, FileNotFoundError) as error:
                    raise SweepError(f"{run.name}: {error}") from error
                runs.append(run)
    return runs


def load_or_write_manifest(out: Path, wanted: dict[str, Any] | None) -> dict[str, Any]:
    """The grid of the sweep in ``out``: the one asked for (written on first use), or the one found."""
    path = out / MANIFEST
    found = yaml.safe_load(path.read_text()) if path.exists() else None
    if wanted is None:
        if found is None:
            raise SweepError(f"{out} holds no {MANIFEST}: give the grid (--preset, --seeds, ...) to start a sweep")
        return found
    if found is not None and found != wanted:
        raise SweepError(f"{out} holds another sweep ({path}); resume it with `socialdqn sweep --out {out}`, "
                         f"or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, yaml.safe_dump(wanted, sort_keys=False))
    return wanted


def state(run_dir: Path) -> str:
    """done (trained to its episodes, then evaluated), resume (a checkpoint to continue from), or new."""
    if not (run_dir / CHECKPOINT_NAME).exists():
        return "new"
    if "greedy" in read_metrics(run_dir):
        data = load_checkpoint(run_dir / CHECKPOINT_NAME)
        if int(data["train_state"]["episode"]) >= int(recorded_config(data, str(run_dir))["episodes"]):
            return "done"
    return "resume"


def run_one(out: str, run: RunSpec, threads: int) -> dict[str, Any]:
    """Train (or resume) one run and evaluate it: the body of a Ray task, also callable directly."""
    import torch

    from socialdqn_agent.cli import main as socialdqn
    from socialdqn_agent.train import resume_run, start_run

    torch.set_num_threads(threads)
    run_dir = Path(out) / run.name
    start = time.perf_counter()
    try:
        how = state(run_dir)
    except CheckpointError as error:  # an unreadable checkpoint, or one that records no config
        return {"run": run.name, "error": str(error)}
    if how == "done":  # e.g. a task Ray retried after its worker died past the evaluation
        return {"run": run.name, "how": how, "greedy": read_metrics(run_dir)["greedy"]["mean_return"],
                "wall_s": 0.0}
    if how == "resume":
        try:
            trainer = resume_run(run_dir)
        except (CheckpointError, ConfigError, OSError, yaml.YAMLError) as error:  # e.g. a config edited on disk
            return {"run": run.name, "error": str(error)}
    else:
        if run_dir.exists():  # killed before its first checkpoint: nothing in it can be resumed
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        config = build_config(run.preset, list(run.overrides), episodes=run.episodes, seed=run.seed)
        trainer = start_run(config, run_dir)
    trainer.train(progress=False)
    code = socialdqn(["evaluate", str(run_dir), "--no-progress"])
    metrics = read_metrics(run_dir, METRICS_NAME)
    if code != 0 or "greedy" not in metrics:
        return {"run": run.name, "error": f"evaluation failed (exit {code})"}
    return {"run": run.name, "how": how, "greedy": metrics["greedy"]["mean_return"],
            "wall_s": round(time.perf_counter() - start, 1)}


def start_ray(address: str | None, num_cpus: int | None) -> None:
    """Join ``address``, or start a one-machine cluster whose every server listens on 127.0.0.1 only.

    Ray resolves a node IP of 127.0.0.1 to the machine's outward address and binds its gRPC servers
    to all interfaces; in its single-machine mode (the flag it uses on macOS and Windows) it takes the
    loopback address instead. The flag is read when ray is first imported, so it is set in the
    environment (for Ray's own processes) and, should ray be imported already, on the module too.
    """
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # nothing leaves the machine
    if address:
        import ray

        ray.init(address=address, include_dashboard=False, log_to_driver=False)
        return
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    import ray
    from ray._private import ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False
    ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)


def run_sweep(out: Path, runs: list[RunSpec], cpus_per_run: int, progress: bool = True) -> list[dict[str, Any]]:
    """Every unfinished run of ``runs`` as one Ray task of ``cpus_per_run`` CPUs; results as they come."""
    import ray
    from ray.exceptions import RayError

    states = {run: state(out / run.name) for run in runs}
    todo = [run for run in runs if states[run] != "done"]
    print(f"sweep {out}: {len(runs)} runs, {len(runs) - len(todo)} done, {len(todo)} to run "
          f"({sum(states[run] == 'resume' for run in todo)} from a checkpoint)")
    task = ray.remote(num_cpus=cpus_per_run)(run_one)
    pending = {task.remote(str(out), run, cpus_per_run): run for run in todo}
    results = []
    with tqdm(total=len(pending), disable=not progress, unit="run", desc="sweep") as bar:
        while pending:
            (finished,), _ = ray.wait(list(pending), num_returns=1)
            run = pending.pop(finished)
            try:
                result = ray.get(finished)
            except RayError as error:  # the task raised, or its worker died: the run can be retried
                result = {"run": run.name, "error": str(error).strip().splitlines()[-1]}
            results.append(result)
            bar.update(1)
            if "error" in result:
                line = f"{result['run']}: error: {result['error']}"
            else:
                line = f"{result['run']}: greedy {result['greedy']:+.2f} ({result['how']}, {result['wall_s']:.0f} s)"
            tqdm.write(line, file=sys.stdout)
    return results


def _sweep(args: argparse.Namespace) -> int:
    out = Path(args.out).resolve()
    wanted = None
    if args.address and args.num_cpus:
        print("socialdqn sweep: error: --num-cpus sizes a local cluster; an existing one (--address) has its own",
              file=sys.stderr)
        return 2
    if args.preset or args.seeds or args.vary or args.set or args.episodes is not None:
        # a preset given as a file is named absolutely: the Ray workers may run in another folder
        presets = [str(Path(p).resolve()) if Path(p).is_file() else p for p in args.preset or ["fast"]]
        wanted = {"presets": presets, "seeds": args.seeds or ["0"], "vary": args.vary,
                  "set": args.set, "episodes": args.episodes}
    try:
        if wanted is not None:
            wanted["seeds"] = parse_seeds([str(s) for s in wanted["seeds"]])
        spec = wanted if args.dry_run and wanted is not None else load_or_write_manifest(out, wanted)
        runs = grid(spec)
    except SweepError as error:
        print(f"socialdqn sweep: error: {error}", file=sys.stderr)
        return 2
    if args.dry_run:
        for run in runs:
            print(f"{run.name}: {state(out / run.name)}")
        return 0
    start_ray(args.address, args.num_cpus)
    results = run_sweep(out, runs, args.cpus_per_run, progress=not args.no_progress)
    failed = [r for r in results if "error" in r]
    print(f"aggregate with: socialdqn aggregate {out}/*/seed*")
    if failed:
        print(f"{len(failed)} run(s) failed; run the same command again to retry them")
    return 1 if failed else 0


def add_parser(sub: Any) -> None:
    sweep = sub.add_parser("sweep", help="train a grid of presets x overrides x seeds in parallel on Ray")
    sweep.add_argument("--out", required=True, help="sweep folder: <out>/<group>/seed<N>/ and sweep.yaml")
    sweep.add_argument("--preset", action="append", help=f"one of {', '.join(preset_names())} (repeatable; "
                                                           "default fast)")
    sweep.add_argument("--seeds", nargs="+", help="seeds and ranges, e.g. 0 1 2 or 0-4 (default 0)")
    sweep.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2",
                       help="a grid axis, e.g. social=true,false or learner.lr=1e-4,2.5e-4 (repeatable)")
    sweep.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="an override every run gets")
    sweep.add_argument("--episodes", type=int, help="episodes per run (default: the preset's)")
    sweep.add_argument("--address", help="join this Ray cluster instead of starting a local one")
    sweep.add_argument("--num-cpus", type=int, help="CPUs of the local cluster (default: all)")
    sweep.add_argument("--cpus-per-run", type=int, default=1, help="CPUs (and torch threads) per run")
    sweep.add_argument("--dry-run", action="store_true", help="list the runs and their state; train nothing")
    sweep.add_argument("--no-progress", action="store_true")
    sweep.set_defaults(func=_sweep)
