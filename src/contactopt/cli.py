"""The ``contactopt`` command: list, model show, run, report, compare, roa.

Exit status: 0 on success, 1 when a check failed (the folder is still written), 2 on bad
usage (the study contract of DESIGN.md).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_list(args) -> int:
    from .robots import all_capture_models, all_models
    from .studies import all_studies

    print("studies:")
    for name, study in all_studies().items():
        print(f"  {name:28s} {study.description}")
    print("models:")
    for name, entry in all_models().items():
        print(f"  {name:28s} {entry.description}")
    print("capture models (chapter 7, polynomial):")
    for name, entry in all_capture_models().items():
        print(f"  {name:28s} {entry.description}")
    return 0


def _cmd_model_show(args) -> int:
    from .robots import build_model
    from .viz.model_plot import draw_model

    try:
        system = build_model(args.name)
    except KeyError as err:
        print(f"error: {err.args[0]}", file=sys.stderr)
        return 2
    print(system.describe())
    out = Path(args.out or f"{args.name}.png")
    draw_model(system, path=out)
    print(f"drawing written to {out}")
    return 0


def _cmd_run(args) -> int:
    from .studies import StudyRun, get_study

    try:
        study = get_study(args.study)
    except KeyError as err:
        print(f"error: {err.args[0]}", file=sys.stderr)
        return 2
    out = Path(args.resume or args.out or f"runs/{study.name}")
    run = StudyRun(study=study.name, out=out, quick=args.quick, seed=args.seed,
                   resume=args.resume is not None, robot=args.robot)
    try:
        study.run(run)
    except KeyboardInterrupt:
        run.notes.append("interrupted by the user: results are partial")
        path = run.write(finished=False)
        print(f"interrupted; partial results in {path.parent}", file=sys.stderr)
        return 1
    path = run.write()
    for name, passed in run.checks.items():
        print(f"  [{'ok' if passed else 'FAILED'}] {name}")
    print(f"{study.name}: {'success' if run.success else 'FAILED'}; results in {path.parent}")
    return 0 if run.success else 1


def _cmd_report(args) -> int:
    from .errors import ModelError
    from .viz.report import write_report

    try:
        path = write_report(Path(args.folder))
    except ModelError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"report written to {path}")
    return 0


def _cmd_compare(args) -> int:
    from .errors import ModelError
    from .viz.compare import write_comparison

    try:
        path = write_comparison(args.first, args.second, args.out)
    except ModelError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"comparison written to {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``contactopt`` argument parser: one subcommand per verb (list, model, run, report,
    compare, roa)."""
    parser = argparse.ArgumentParser(prog="contactopt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list studies and models").set_defaults(func=_cmd_list)

    model = sub.add_parser("model", help="inspect a model of the zoo")
    model_sub = model.add_subparsers(dest="model_command", required=True)
    show = model_sub.add_parser("show", help="print a model and draw its nominal pose")
    show.add_argument("name")
    show.add_argument("--out", help="PNG path (default NAME.png)")
    show.set_defaults(func=_cmd_model_show)

    run = sub.add_parser("run", help="run a study end to end")
    run.add_argument("study")
    run.add_argument("--out", help="output folder (default runs/STUDY)")
    run.add_argument("--quick", action="store_true", help="small version for CI")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--robot", help="the robot, for studies that take several")
    run.add_argument("--resume", metavar="DIR",
                     help="continue in DIR from the checkpoints an earlier run left there")
    run.set_defaults(func=_cmd_run)

    report = sub.add_parser("report", help="rebuild report.html of a saved study folder")
    report.add_argument("folder")
    report.set_defaults(func=_cmd_report)

    compare = sub.add_parser("compare", help="two study folders side by side")
    compare.add_argument("first")
    compare.add_argument("second")
    compare.add_argument("--out", default="compare.html")
    compare.set_defaults(func=_cmd_compare)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _register_roa(sub) -> None:
    from .sos.roa_cli import register

    register(sub)


_EXTRA_COMMANDS = (_register_roa,)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``contactopt`` command; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
