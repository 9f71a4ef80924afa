"""Draw the figures and write the self-contained HTML report of a run directory.

Reads ``results.csv``, ``analysis.json``, ``config.json``, ``environment.json`` and the chosen
grasp's trajectory; writes ``figures/*.png|svg`` and ``report.html`` (no external resources).
Never re-simulates and needs no trajectories (without them the 3D view shows the object at
rest with the grasp poses); ``--partial`` first tables the grasps a stopped run has finished,
and ``--snapshot DIR`` copies those of a run still in progress into DIR and reports there
(the run is only read). The grasp shown first (3D view and force-space picture) is a plan's
best grasp, else the successful grasp with the largest Q_sec, unless ``--grasp TASK_ID`` is
given. Holds the run directory's lock while it writes, so it refuses a run that is still in
progress (use ``--snapshot`` for one).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="run directory (from `softgrasp run`/`plan`)")
    parser.add_argument("--grasp", default=None, metavar="TASK_ID",
                        help="grasp shown in 3D (default: the best by Q_sec)")
    parser.add_argument("--reanalyse", action="store_true",
                        help="rebuild analysis.json from results.csv first")
    parser.add_argument("--partial", action="store_true",
                        help="a stopped run: table and analyse the grasps finished so far "
                             "first (a run still in progress holds the lock: an error)")
    parser.add_argument("--snapshot", type=Path, default=None, metavar="DIR",
                        help="a run in progress: copy the grasps finished so far into DIR (a "
                             "new or empty folder) and table and report them there; the run "
                             "itself is only read")


FIGURE_FUNCTIONS = {"metric_vs_ground_truth": "plot_metric_vs_ground_truth",
                    "quality_vs_force": "plot_quality_vs_force", "timing": "plot_timing",
                    "success_rates": "plot_success_rates",
                    "convergence": "plot_convergence"}
"""FigureKind value -> the :mod:`softgrasp.plotting.figures` function that draws it (a test
checks that every :class:`~softgrasp.experiments.results.FigureKind` has one)."""


def draw_figures(run_dir: str | os.PathLike, figures) -> dict[str, Path]:
    """Draw each :class:`~softgrasp.experiments.results.FigureSpec` to ``figures/<stem>``;
    returns stem -> SVG path."""
    from softgrasp.experiments.results import FigureKind
    from softgrasp.plotting import figures as plotting

    folder = Path(run_dir) / "figures"
    drawn = {}
    for spec in figures:
        function = getattr(plotting, FIGURE_FUNCTIONS[spec.kind])
        args = dict(spec.args)
        if spec.kind == FigureKind.TIMING and args.get("reference"):
            args["reference"] = {k: tuple(v) for k, v in args["reference"].items()}
        paths = function(out_stem=folder / spec.stem, **args)
        drawn[spec.stem] = next(p for p in paths if p.suffix == ".svg")
    return drawn


def write_run_report(run_dir: str | os.PathLike, *, grasp: str | None = None,
                     reanalyse: bool = False) -> Path:
    """Figures and ``report.html`` of a run directory; returns the report's path."""
    from softgrasp._files import locked_folder

    run_dir = Path(run_dir)
    with locked_folder(run_dir, create=False):
        return _write_locked(run_dir, grasp=grasp, reanalyse=reanalyse)


def _check_inputs(run_dir: Path, rows, analysis) -> None:
    """The run's files agree with each other (``--grasp`` is checked by the report)."""
    from softgrasp.errors import RunDirectoryError
    from softgrasp.experiments.payload import TASK_LIST, read_task_list

    if not rows:
        raise RunDirectoryError(f"{run_dir / 'results.csv'} has no rows; finish the run with "
                                "`softgrasp run`, or table a stopped one with --partial")
    if (run_dir / TASK_LIST).exists() and "tasks_finished" not in analysis.summary:
        total = len(read_task_list(run_dir))
        if total != len(rows):
            raise RunDirectoryError(
                f"{run_dir / 'results.csv'} has {len(rows)} rows but the run has {total} tasks "
                f"(cut short, or the run was stopped); resume it with `softgrasp run`, or give "
                f"--partial")


def _write_locked(run_dir: Path, *, grasp: str | None, reanalyse: bool) -> Path:
    from softgrasp.experiments.report import report_sections
    from softgrasp.experiments.results import load_analysis, read_results
    from softgrasp.experiments.run import analyse_run, check_run_files
    from softgrasp.plotting.report import Section, write_report

    check_run_files(run_dir)
    analysis = analyse_run(run_dir) if reanalyse else load_analysis(run_dir)
    rows = read_results(run_dir)
    _check_inputs(run_dir, rows, analysis)
    title, contents, footer = report_sections(run_dir, rows, analysis=analysis, grasp=grasp)
    sections = []
    for content in contents:
        drawn = draw_figures(run_dir, content.figures)
        sections.append(Section(
            heading=content.heading, paragraphs=content.paragraphs, items=content.items,
            tables=content.tables, scene=content.scene, folded=content.folded,
            figures=[(spec.caption, drawn[spec.stem]) for spec in content.figures]))
    return write_report(run_dir / "report.html", title, sections, footer=footer)


def run(args: argparse.Namespace) -> int:
    from softgrasp.errors import InvalidInputError

    if not args.run_dir.is_dir():
        raise InvalidInputError(f"{args.run_dir}: no such run directory" if not
                                args.run_dir.exists() else f"{args.run_dir}: is a file, not a "
                                "run directory")
    snapshot = getattr(args, "snapshot", None)  # callers may build the namespace by hand
    if snapshot is not None:
        from softgrasp.experiments.run import snapshot_run

        finished, total = snapshot_run(args.run_dir, snapshot)
        print(f"{args.run_dir}: {finished} of {total} grasps finished; snapshot in "
              f"{snapshot}")
        path = write_run_report(snapshot, grasp=args.grasp)
        print(f"report: {path}")
        return 0
    if args.partial:
        from softgrasp.experiments.run import tabulate_finished

        finished, total = tabulate_finished(args.run_dir)
        print(f"{args.run_dir}: {finished} of {total} grasps finished")
    if not (args.run_dir / "results.csv").exists():
        raise InvalidInputError(f"{args.run_dir} is not a finished run directory (no "
                                "results.csv); run `softgrasp run` first, or give --partial for a "
                                "stopped run")
    path = write_run_report(args.run_dir, grasp=args.grasp, reanalyse=args.reanalyse)
    print(f"report: {path}")
    return 0
