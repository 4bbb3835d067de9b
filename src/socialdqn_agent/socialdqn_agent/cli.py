"""The ``socialdqn`` command: train (in-process or offline from bags), evaluate, report, inspect bags.

On a robot install (``socialdqn_agent`` without its ``training`` extra) only the bag commands work; the
others say in one line what to install. So this module imports the training side inside the commands.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from socialdqn_common.errors import CommandError
from socialdqn_data.bag import BagError

from socialdqn_agent.checkpoint import CheckpointError
from socialdqn_agent.presets import ConfigError, preset_names
from socialdqn_agent.runs import DEFAULT_POLICIES, POLICIES, STYLE_METRICS

DEFAULT_PRESET = "paper"  # socialdqn train's, unless --preset names another

if TYPE_CHECKING:  # the training side, imported inside the commands
    from socialdqn_agent.config import TrainConfig
    from socialdqn_agent.distill import Teacher
    from socialdqn_agent.evaluate import EvaluationTarget
    from socialdqn_agent.gate import Gate

COMMANDS = "socialdqn.commands"  # entry points of other packages' subcommands: add_parser(subparsers)


def training_side() -> set[str]:
    """The distributions of ``socialdqn_agent[training]`` (sim_human, matplotlib, Ray, ...), from its metadata."""
    return {re.split(r"[<>=!~ ;\[]", requirement, maxsplit=1)[0].lower().replace("-", "_")
            for requirement in metadata.requires("socialdqn_agent") or [] if 'extra == "training"' in requirement}


def _gate(args: argparse.Namespace) -> Gate | None:
    """The ``--min-return``/``--tries`` gate, or None without it; refused with ``--resume`` (one run goes on)."""
    from socialdqn_agent.gate import DEFAULT_TRIES, Gate

    if args.min_return is None:
        if args.tries is not None:
            raise ConfigError("--tries goes with --min-return")
        return None
    if args.resume:
        raise ConfigError("--resume continues one run: no --min-return or --tries")
    return Gate(args.min_return, args.tries or DEFAULT_TRIES)


def _train_once_or_gated(train: Callable[[int], Path], seed: int, device: str, gate: Gate | None,
                         progress: bool) -> None:
    """``train(seed)``, or with a gate its tries (each scored on ``device``, where it trained) and the kept one."""
    from socialdqn_agent.gate import gate_score, run_gated

    if gate is None:
        train(seed)
        return
    kept = run_gated(train, lambda run_dir: gate_score(run_dir, device, progress), seed, gate)
    print(f"kept: {kept.run_dir}")


def _train(args: argparse.Namespace) -> int:
    from socialdqn_agent.config import build_config
    from socialdqn_agent.runs import new_run_dir
    from socialdqn_agent.train import resume_run, start_run

    gate = _gate(args)
    if args.resume:
        given = [flag for flag, value in (("--preset", args.preset), ("--episodes", args.episodes),
                                          ("--seed", args.seed), ("--no-social", args.no_social),
                                          ("--device", args.device), ("--set", args.set),
                                          ("--runs-dir", args.runs_dir), ("--distill", args.distill))
                 if value is not None and value is not False and value != []]  # --seed 0 is given too
        if given:  # each would be silently ignored: the run goes on with the config it recorded
            raise ConfigError(f"--resume continues a run in its own folder with its own config: no {', '.join(given)}")
        run_dir = Path(args.resume).resolve()
        trainer = resume_run(run_dir)
        print(f"resuming {run_dir} at episode {trainer.episode}")
        print(f"checkpoint: {trainer.train(progress=not args.no_progress)}")
        return 0

    def configured(seed: int | None) -> TrainConfig:
        return build_config(args.preset or DEFAULT_PRESET, args.set, episodes=args.episodes, seed=seed,
                            social=False if args.no_social else None, device=args.device)

    def train(seed: int) -> Path:
        config = configured(seed)
        run_dir = new_run_dir(args.runs_dir or "runs", link=gate is None)  # a gate links its kept try
        trainer = start_run(config, run_dir)
        network = trainer.learner.online
        print(f"run folder: {run_dir}")
        print(f"network: {type(network).__name__}, {network.parameter_count():,} parameters "
              f"({config.env.num_emotion_classes} emotion classes), device {trainer.learner.device}")
        print(f"checkpoint: {trainer.train(progress=not args.no_progress)}")
        return run_dir

    first = configured(args.seed)
    if args.distill:
        _train_and_distil(train, first, gate, args.runs_dir or "runs", not args.no_progress)
    else:
        _train_once_or_gated(train, first.seed, first.torch_device(), gate, not args.no_progress)
    return 0


def _train_and_distil(train: Callable[[int], Path], first: TrainConfig, gate: Gate | None, runs_dir: str,
                      progress: bool) -> None:
    """``socialdqn train --distill``: the teacher ``train(seed)`` gives, distilled into a student of the same
    seed in the default student style; with a gate, the pair is one try (:func:`gate.run_pair_gated`)."""
    from socialdqn_agent.distill import check_student, load_teacher
    from socialdqn_agent.gate import gate_score, run_pair_gated

    try:
        check_student(first)  # refused before the teacher trains
    except ConfigError as error:
        raise ConfigError(f"--distill: {error}; train the teacher in another style, e.g. --set "
                          "env.camera_style=flat (make run's)") from error

    def student(teacher_dir: Path, seed: int) -> Path:
        return _student_run(load_teacher(teacher_dir), None, [], seed, runs_dir, progress, link=gate is None)

    if gate is None:
        student(train(first.seed), first.seed)
        return
    teacher, kept = run_pair_gated(train, student, lambda run_dir: gate_score(run_dir, first.torch_device(), progress),
                                   first.seed, gate)
    print(f"kept: {kept.run_dir} (its teacher: {teacher.run_dir})")


def _student_run(teacher: Teacher, style: str | None, overrides: list[str], seed: int, runs_dir: str,
                 progress: bool, link: bool) -> Path:
    """One distillation of ``teacher`` into a new run folder under ``runs_dir`` (``latest`` moved if ``link``)."""
    from socialdqn_agent.distill import distill, student_config
    from socialdqn_agent.runs import new_run_dir

    config = student_config(teacher, style, overrides, seed)
    print(f"teacher: {teacher.record['checkpoint']} (sha256 {teacher.record['sha256']}), "
          f"{teacher.record['camera_style']} style; student: {config.env.camera_style} style")
    run_dir = new_run_dir(runs_dir, link=link)
    print(f"run folder: {run_dir}")
    print(f"checkpoint: {distill(teacher, config, run_dir, progress=progress)}")
    return run_dir


def _print_result(policy: str, result: dict) -> None:
    print(f"{policy:>6}: {result['mean_return']:+.2f} +- {result['std_return']:.2f} "
          f"(with time-outs {result['mean_return_with_timeout']:+.2f}); handshakes "
          f"{result['handshake_success']} ok / {result['handshake_fail']} failed; waves "
          f"{result['wave_success']} ok / {result['wave_fail']} failed")
    if "emotion_actions" in result:
        print("  its action per emotion: " + ", ".join(f"{k} {v}" for k, v in result["emotion_actions"].items()))


def _print_kept(target: EvaluationTarget, metrics: dict) -> None:
    """In another style than the run's own: the share of its own-style advantage over random it keeps here,
    where both styles have greedy and random results of the same protocol (runs x steps)."""
    from socialdqn_agent.evaluate import protocol
    from socialdqn_agent.metrics import share_kept
    from socialdqn_agent.runs import METRICS_NAME, read_metrics

    own = read_metrics(target.metrics_path.parent, METRICS_NAME)
    entries = [results.get(policy) for results in (own, metrics) for policy in ("greedy", "random")]
    if None in entries or len({protocol(entry) for entry in entries}) != 1:
        print("share kept: needs greedy and random results of one protocol (runs, steps, seed) in both styles "
              f"(socialdqn evaluate {target.metrics_path.parent} [--style S])")
        return
    own_greedy, own_random, greedy, random = (entry["mean_return"] for entry in entries)
    kept = share_kept(greedy, random, own_greedy, own_random)
    where = f"its {target.trained_style} style's advantage over random ({own_greedy:+.2f} greedy, {own_random:+.2f})"
    print(f"keeps {kept:.0%} of {where}" if kept is not None else f"nothing to keep: {where}")


def _evaluate(args: argparse.Namespace) -> int:
    from socialdqn_agent.evaluate import evaluate_policies, load_target, protocol, record_results
    from socialdqn_agent.runs import bags_in_style

    target = load_target(args.run, args.style)
    if target.env.camera_style != target.trained_style:
        print(f"style: {target.env.camera_style} (trained in {target.trained_style}); results in "
              f"{target.metrics_path.name}")
    in_domain = bags_in_style(target.config.raw, target.env.camera_style)
    if in_domain:
        print(f"note: trained on {len(in_domain)} bag(s) recorded in the {target.env.camera_style} style "
              f"({', '.join(in_domain)}): this return is in-domain, not a measure of transfer")
    results = evaluate_policies(target, args.policy or DEFAULT_POLICIES, args.runs, args.steps, args.seed,
                                args.threads, progress=not args.no_progress, on_result=_print_result)
    metrics = record_results(target, results)
    for floor in ("random", "emotion-only"):
        if "greedy" not in metrics or floor not in metrics:
            continue
        if protocol(metrics["greedy"]) != protocol(metrics[floor]):  # e.g. one of them kept from another call
            print(f"greedy and {floor} are on record from other protocols (runs, steps, seed): not compared; "
                  f"evaluate both with the same options")
            continue
        gap = metrics["greedy"]["mean_return"] - metrics[floor]["mean_return"]
        print(f"greedy {'beats' if gap > 0 else 'does NOT beat'} {floor} by {gap:+.2f} per run")
    if target.env.camera_style != target.trained_style and not in_domain:
        _print_kept(target, metrics)
    print(f"metrics: {target.metrics_path}")
    return 0


def _agreement(args: argparse.Namespace) -> int:
    from socialdqn_agent.agreement import decision_agreement, recorded_teacher, reference_of
    from socialdqn_agent.evaluate import load_target
    from socialdqn_agent.runs import agreement_name, write_metrics

    target = load_target(args.run, args.style)
    reference = reference_of(target, args.reference)
    print(f"the run in the {target.env.camera_style} style against {reference.record['checkpoint']} in the "
          f"{reference.config.env.camera_style} style")
    result = decision_agreement(target, reference, args.runs, args.steps, args.seed, args.threads,
                                progress=not args.no_progress)
    teacher = recorded_teacher(target)
    name = agreement_name(target.env.camera_style, reference.record["sha256"], teacher and teacher["sha256"])
    write_metrics(target.metrics_path.parent, result, name)
    print(f"same action as the reference: {result['agreement']:.1%} of {result['states']} states "
          f"(emotion-only: {result['emotion_only_agreement']:.1%}); the run's greedy return on them "
          f"{result['mean_return']:+.2f}")
    for emotion, row in result["by_emotion"].items():
        if row["states"]:
            print(f"  {emotion}: {row['agreement']:.1%} (emotion-only {row['emotion_only_agreement']:.1%}) "
                  f"of {row['states']}")
    print(f"agreement: {target.metrics_path.parent / name}")
    return 0


def _train_offline(args: argparse.Namespace) -> int:
    from socialdqn_agent.config import build_config
    from socialdqn_agent.offline import load_init, train_offline
    from socialdqn_agent.runs import link_latest, new_run_dir

    overrides = [*args.set, *([f"offline.updates={args.updates}"] if args.updates is not None else [])]
    config = build_config(args.preset, overrides, seed=args.seed, social=False if args.no_social else None,
                          device=args.device)
    init = load_init(args.init, config) if args.init else None  # refused before a run folder exists
    run_dir = new_run_dir(args.runs_dir, link=False)  # latest moves once there is a checkpoint to point at
    print(f"run folder: {run_dir}")
    if init is not None:
        print(f"fine-tuning {init.record['checkpoint']} (sha256 {init.record['sha256']}), fresh optimizer")
    checkpoint = train_offline(config, [Path(b) for b in args.bags], run_dir, progress=not args.no_progress,
                               init=init)
    link_latest(run_dir)
    print(f"checkpoint: {checkpoint}")
    return 0


def _distill(args: argparse.Namespace) -> int:
    from socialdqn_agent.distill import distill, load_teacher, resume_distillation, student_config
    from socialdqn_agent.runs import link_latest

    gate = _gate(args)
    if args.resume:
        if args.style or args.steps is not None or args.seed is not None or args.set or args.runs_dir:
            raise ConfigError("--resume continues a distillation in its own folder with its own config: no "
                              "--style, --steps, --seed, --set or --runs-dir")
        run_dir = Path(args.resume).resolve()
        teacher, config, saved = resume_distillation(run_dir)
        link_latest(run_dir)
        print(f"resuming {run_dir} at step {saved['train_state']['steps']} of {config.distill.steps}; "
              "replaying its actions to rebuild the labelled states")
        checkpoint = distill(teacher, config, run_dir, progress=not args.no_progress, resume=saved)
        print(f"checkpoint: {checkpoint}")
        return 0
    teacher = load_teacher(args.teacher)
    overrides = [*args.set, *([f"distill.steps={args.steps}"] if args.steps is not None else [])]
    first = student_config(teacher, args.style, overrides, args.seed)  # refused before a run folder exists

    def student(seed: int) -> Path:
        return _student_run(teacher, args.style, overrides, seed, args.runs_dir or "runs", not args.no_progress,
                            link=gate is None)

    _train_once_or_gated(student, first.seed, first.torch_device(), gate, not args.no_progress)
    return 0


def _bag_info(args: argparse.Namespace) -> int:
    from socialdqn_data.bag import bag_summary

    print(bag_summary(Path(args.bag)))
    return 0


def _bag_recover(args: argparse.Namespace) -> int:
    from socialdqn_data.bag import recover_bag

    output, counts = recover_bag(Path(args.bag), Path(args.output) if args.output else None)
    print(f"recovered {sum(counts.values())} messages on {len(counts)} topics into {output}")
    for topic, count in sorted(counts.items()):
        print(f"  {topic}: {count}")
    return 0


def _aggregate(args: argparse.Namespace) -> int:
    from socialdqn_agent.aggregate import AggregateError, aggregate, format_table, write_outputs

    try:
        result = aggregate(args.runs, style=args.style, seed=args.seed, reps=args.reps, window=args.window,
                           progress=not args.no_progress)
    except AggregateError as error:
        print(f"socialdqn aggregate: error: {error}", file=sys.stderr)
        return 2
    print(format_table(result), end="")
    if args.out:
        for path in write_outputs(result, Path(args.out)):
            print(path)
    return 0


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not >= 1")
    return value


def _report(args: argparse.Namespace) -> int:
    from socialdqn_agent.report import make_report

    for path in make_report(Path(args.run)):
        print(path)
    return 0


def _camera_styles(training: bool = False) -> tuple[str, ...] | None:
    """The styles ``--style`` takes (only those training may use, with ``training``); None on a robot install,
    where the commands that render refuse anyway."""
    try:
        from sim_human.styles import STYLES, TRAINING_STYLES
    except ModuleNotFoundError:
        return None
    return TRAINING_STYLES if training else STYLES


def _raise(error: Exception) -> Callable[[argparse.Namespace], int]:
    def command(args: argparse.Namespace) -> int:
        raise error
    return command


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    try:
        from socialdqn_agent.sweep import add_parser
    except ModuleNotFoundError as missing:  # a robot install: `socialdqn sweep` says what to install
        stub = sub.add_parser("sweep", help="train a grid in parallel on Ray (training side)", add_help=False)
        stub.add_argument("ignored", nargs=argparse.REMAINDER)
        stub.set_defaults(func=_raise(missing))
        return
    add_parser(sub)


def _add_gate(command: argparse.ArgumentParser) -> None:
    command.add_argument("--min-return", type=float, metavar="R",
                         help="keep the first try whose greedy return in its own style (the paper's protocol on "
                              "episodes of its own) is at least R, training again with the next seed otherwise "
                              "(make run: 8); each try's verdict in its gate.json. It selects: never for "
                              "measuring a recipe")
    command.add_argument("--tries", type=_positive,
                         help="with --min-return: at most this many tries, then the best is kept (default 3; with "
                              "train --distill the best student, and if no teacher passed, the best teacher "
                              "is distilled once)")


def parser() -> argparse.ArgumentParser:
    styles = _camera_styles()
    main = argparse.ArgumentParser(prog="socialdqn", description=__doc__.split("\n\n")[0])
    sub = main.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="train against the in-process simulated human")
    train.add_argument("--preset", help=f"one of {', '.join(preset_names())}, or a YAML path (default "
                                        f"{DEFAULT_PRESET})")
    train.add_argument("--episodes", type=int)
    train.add_argument("--seed", type=int)
    train.add_argument("--no-social", action="store_true", help="image-only network (the paper's ablation)")
    train.add_argument("--device", help="auto | cpu | cuda[:N]")
    train.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a preset value, e.g. --set learner.lr=1e-4 (repeatable)")
    train.add_argument("--runs-dir", help="where run folders go (default runs)")
    train.add_argument("--resume", metavar="RUN", help="continue a killed run from its last checkpoint")
    train.add_argument("--distill", action="store_true",
                       help="then distil the trained run (in another style, e.g. --set env.camera_style=flat) into "
                            "a student in the randomized style with the same seed (socialdqn distill); with "
                            "--min-return the teacher and its student are one try: a student under R is followed "
                            "by a new teacher with the next seed (make run)")
    train.add_argument("--no-progress", action="store_true")
    _add_gate(train)
    train.set_defaults(func=_train)

    evaluate = sub.add_parser("evaluate", help="the paper's protocol: greedy, random and/or emotion-only policy")
    evaluate.add_argument("run", help="run folder (e.g. runs/latest) or checkpoint file")
    evaluate.add_argument("--policy", action="append", choices=POLICIES,
                          help=f"policy to evaluate (repeatable; default {' and '.join(DEFAULT_POLICIES)})")
    evaluate.add_argument("--style", choices=styles,
                          help="camera style to render in (default: the run's); another style's results go to "
                          + STYLE_METRICS.format(style="<style>"))
    evaluate.add_argument("--runs", type=_positive, help="default: the run's config (paper: 5)")
    evaluate.add_argument("--steps", type=_positive, help="consecutive steps per run (paper: 500)")
    evaluate.add_argument("--seed", type=int, default=0)
    evaluate.add_argument("--threads", type=_positive, default=1,
                          help="torch CPU threads (default 1: the policy acts on one state at a time, where a "
                               "second thread gains little and, with other work on the cores, costs ~10x the CPU)")
    evaluate.add_argument("--no-progress", action="store_true")
    evaluate.set_defaults(func=_evaluate)

    agreement = sub.add_parser("agreement", help="how often the run chooses what a reference policy chooses on "
                               "its own style's picture of the same state (default: the teacher it was distilled from)")
    agreement.add_argument("run", help="run folder (e.g. runs/latest) or checkpoint file")
    agreement.add_argument("--style", choices=styles, help="camera style the run is shown (default: its own)")
    agreement.add_argument("--reference", metavar="RUN", help="the reference run (default: the run's recorded "
                           "teacher); shown its own training style, in the same world")
    agreement.add_argument("--runs", type=_positive, help="default: the run's config (paper: 5)")
    agreement.add_argument("--steps", type=_positive, help="consecutive steps per run (paper: 500)")
    agreement.add_argument("--seed", type=int, default=0)
    agreement.add_argument("--threads", type=_positive, default=1, help="torch CPU threads")
    agreement.add_argument("--no-progress", action="store_true")
    agreement.set_defaults(func=_agreement)

    offline = sub.add_parser("train-offline", help="train on transitions recorded by the node graph")
    offline.add_argument("--bags", nargs="+", required=True, help="bag folders (with metadata.yaml)")
    offline.add_argument("--preset", default="fast", help=f"one of {', '.join(preset_names())}, or a YAML path")
    offline.add_argument("--updates", type=int, help="gradient updates (default: the preset's offline.updates)")
    offline.add_argument("--init", metavar="RUN", help="fine-tune: both networks start from this run folder's "
                         "(or checkpoint file's) weights, the optimizer fresh; e.g. with --set learner.lr=1e-4")
    offline.add_argument("--seed", type=int)
    offline.add_argument("--no-social", action="store_true")
    offline.add_argument("--device", help="auto | cpu | cuda[:N]")
    offline.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    offline.add_argument("--runs-dir", default="runs")
    offline.add_argument("--no-progress", action="store_true")
    offline.set_defaults(func=_train_offline)

    student = sub.add_parser("distill", help="teach a trained run's Q-values to a student in another camera style")
    source = student.add_mutually_exclusive_group(required=True)
    source.add_argument("--teacher", metavar="RUN", help="trained run folder or checkpoint file")
    source.add_argument("--resume", metavar="RUN", help="continue a killed distillation from its last checkpoint, "
                        "with its own config and teacher")
    student.add_argument("--style", choices=_camera_styles(training=True),
                         help="the student's camera style (default: the randomized style)")
    student.add_argument("--steps", type=_positive, help="default: the config's distill.steps")
    student.add_argument("--seed", type=int, help="default: the teacher's")
    student.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                         help="override a value of the teacher's config, e.g. --set distill.lr=5e-5")
    student.add_argument("--runs-dir", help="where the run folder goes (default: runs)")
    student.add_argument("--no-progress", action="store_true")
    _add_gate(student)
    student.set_defaults(func=_distill)

    info = sub.add_parser("bag-info", help="topics, message counts and transitions of a bag")
    info.add_argument("bag")
    info.set_defaults(func=_bag_info)

    recover = sub.add_parser("bag-recover", help="rewrite a bag whose recorder was killed as a complete bag")
    recover.add_argument("bag")
    recover.add_argument("--output", help="new bag folder (default: <bag>-recovered)")
    recover.set_defaults(func=_bag_recover)

    report = sub.add_parser("report", help="PNG plots of the paper's figures for a run")
    report.add_argument("run")
    report.set_defaults(func=_report)

    aggregate = sub.add_parser("aggregate", help="mean and IQM with bootstrap CIs over seeds of evaluated runs")
    aggregate.add_argument("runs", nargs="+", help="run folders (each trained and evaluated)")
    aggregate.add_argument("--out", help="also write aggregate.json, aggregate.md, intervals.png, curves.png here")
    aggregate.add_argument("--style", choices=styles,
                           help="aggregate the evaluations in this camera style (socialdqn evaluate --style), "
                                "with the share of the in-style advantage kept")
    aggregate.add_argument("--seed", type=int, default=0, help="of the bootstrap")
    aggregate.add_argument("--reps", type=_positive, default=2000, help="bootstrap resamples")
    aggregate.add_argument("--window", type=_positive, default=50, help="episodes of the learning-curve smoothing")
    aggregate.add_argument("--no-progress", action="store_true")
    aggregate.set_defaults(func=_aggregate)

    _add_sweep(sub)
    for entry in metadata.entry_points(group=COMMANDS):  # e.g. `socialdqn referee` from socialdqn_referee
        entry.load()(sub)
    return main


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, CheckpointError, BagError, FileNotFoundError, CommandError) as error:
        print(f"socialdqn {args.command}: error: {error}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as error:
        if (error.name or "").split(".")[0] not in training_side():
            raise
        print(f"socialdqn {args.command}: error: {error.name} is not installed: this command is part of the "
              "training side (pip install 'socialdqn_agent[training]'); a robot install has the bag commands",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
