"""``socialdqn referee export | serve | score | add-policy``: from recorded bags to the paper's Table 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _export(args: argparse.Namespace) -> int:
    from socialdqn_referee.export import cell_counts, export_study

    manifest = export_study([Path(b) for b in args.bags], Path(args.out), n=args.n, seed=args.seed,
                            runs=[Path(r) for r in args.policies or []], progress=not args.no_progress)
    scenarios = manifest["scenarios"]
    print(f"study {args.out}: {len(scenarios)} scenarios from {manifest['transitions_available']} usable "
          f"transitions; policies {', '.join(manifest['policies'])}")
    if len(scenarios) < args.n:
        print(f"warning: only {len(scenarios)} usable transitions, fewer than --n {args.n}", file=sys.stderr)
    print(cell_counts(manifest))
    print(f"next: socialdqn referee serve {args.out}")
    return 0


def _serve(args: argparse.Namespace) -> int:
    from socialdqn_referee.server import serve

    serve(Path(args.study), host=args.host, port=args.port)
    return 0


def _score(args: argparse.Namespace) -> int:
    from socialdqn_referee.score import format_table, score_study, write_results

    study = Path(args.study)
    scores = score_study(study, Path(args.answers) if args.answers else None)
    print(format_table(scores))
    out = Path(args.out) if args.out else study / "results"
    for path in write_results(scores, out):
        print(path)
    return 0


def _add_policy(args: argparse.Namespace) -> int:
    from socialdqn_referee.policies import add_policy

    name, counts = add_policy(Path(args.study), Path(args.run), args.name)
    print(f"study {args.study}: policy {name} added, greedy on its scenarios' frames: "
          + ", ".join(f"{action} {n}" for action, n in counts.items()))
    print(f"next: socialdqn referee score {args.study}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    referee = sub.add_parser("referee", help="the referee study: export scenarios, serve the page, score")
    steps = referee.add_subparsers(dest="referee_command", required=True)

    export = steps.add_parser("export", help="pick scenarios from bags into a study folder")
    export.add_argument("--bags", nargs="+", required=True, help="bag folders (with metadata.yaml)")
    export.add_argument("--n", type=int, default=100, help="scenarios (paper: 100)")
    export.add_argument("--seed", type=int, default=0)
    export.add_argument("--policies", nargs="+", metavar="RUN", help="also record these runs' greedy actions")
    export.add_argument("--out", required=True, help="new study folder, e.g. studies/pilot")
    export.add_argument("--no-progress", action="store_true")
    export.set_defaults(func=_export)

    serve = steps.add_parser("serve", help="the referee web page for a study")
    serve.add_argument("study")
    serve.add_argument("--host", default="127.0.0.1", help="127.0.0.1 unless referees use other machines")
    serve.add_argument("--port", type=int, default=8080)
    serve.set_defaults(func=_serve)

    score = steps.add_parser("score", help="Table 2 from the referees' answers")
    score.add_argument("study")
    score.add_argument("--answers", help="answers folder (default: <study>/answers)")
    score.add_argument("--out", help="results folder (default: <study>/results)")
    score.set_defaults(func=_score)

    add = steps.add_parser("add-policy", help="judge another run on a study: its greedy action on every scenario")
    add.add_argument("study")
    add.add_argument("run", help="run folder or checkpoint")
    add.add_argument("--name", help="the policy's name in the study (default: the run folder's name)")
    add.set_defaults(func=_add_policy)
