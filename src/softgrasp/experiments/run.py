"""One run directory per experiment (``docs/experiments-protocols.md#run-directories``),
resumable.

``run_experiment(config, out_dir)`` runs the experiment ``config.name`` selects (an
:class:`~softgrasp.experiments.protocol.Experiment` of :data:`EXPERIMENT_REGISTRY`) and writes::

    out_dir/
      config.toml        the configuration as given (or as resolved, when built from a name)
      config.json        every resolved value
      environment.json   Python, library versions, git revision, CPU count
      tasks.json         every task with its payload (:mod:`softgrasp.experiments.payload`)
      tasks/*.json       one atomic result per grasp (the runner's resume state)
      trajectories/*.h5  one trajectory per grasp
      results.csv        one row per task (ok or not), unit-suffixed columns
      analysis.json      the experiment's tables, stated parameters and figure specifications
      (plan only) ranking.json, top_grasps.h5, top_grasps.json

Figures and ``report.html`` are drawn from these files by the presentation layer
(``softgrasp report RUN_DIR``, :mod:`softgrasp.cli._report`), since ``experiments`` must not
import ``plotting``; ``softgrasp run`` does both.

Safety rules:

- the whole configuration is checked (values, metric options, mesh files) before the run
  directory is created, and a new run directory that fails before any grasp finished is
  removed again;
- one process at a time: the run holds an exclusive lock on the directory
  (:func:`softgrasp._files.locked_folder`; a second run or report gets an error naming the
  holder's pid and host);
- temporary files of killed writers are deleted on start and skipped by every loader;
- restarting with the same simulation settings resumes: finished grasps are skipped. A changed
  analysis section or worker count (:meth:`ExperimentConfig.simulation_dict`) reuses every
  finished grasp and only re-analyses. Other changes are refused while the directory holds a
  successful grasp; a directory whose grasps all failed (or that has none) is reset for the
  corrected configuration;
- a run whose every grasp failed writes ``results.csv`` and raises
  :class:`~softgrasp.errors.RunFailedError` (``softgrasp run`` exits with 2).

``ray_address`` runs the same tasks with Ray (``ray.remote`` over the same evaluate function,
results written by the driver in the same format); it needs ``pip install softgrasp[ray]``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import sys
import time
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from softgrasp._files import (
    check_output_dir,
    describe_os_error,
    locked_folder,
    remove_temporaries,
    write_text_atomic,
)
from softgrasp.errors import (
    InvalidConfigError,
    InvalidMeshError,
    MeshQualityWarning,
    OutputPathError,
    RunConfigMismatchError,
    RunDirectoryError,
    RunFailedError,
)
from softgrasp.experiments import (
    convergence,
    force_sweep,
    monotonicity,
    plan,
    planning,
    timing,
)
from softgrasp.experiments.config import (
    EXPERIMENTS,
    ExperimentConfig,
    ExperimentKind,
    config_from_dict,
    config_json,
    config_toml,
    load_config,
    parse_config,
    read_config_text,
)
from softgrasp.experiments.evaluate import evaluate_grasp, load_mesh, object_sources
from softgrasp.experiments.payload import (
    TASK_LIST,
    GraspPayload,
    read_task_list,
    write_task_list,
)
from softgrasp.experiments.protocol import Experiment
from softgrasp.experiments.provenance import environment
from softgrasp.experiments.results import Analysis, read_results
from softgrasp.experiments.runner import (
    Evaluate,
    Task,
    TaskStatus,
    _run_one,
    load_results,
    run_tasks,
    task_path,
    write_json_atomic,
)
from softgrasp.experiments.table import write_csv

logger = logging.getLogger(__name__)

EXPERIMENT_REGISTRY: Mapping[ExperimentKind, Experiment] = MappingProxyType({
    experiment.kind: experiment for experiment in (
        monotonicity.EXPERIMENT, force_sweep.EXPERIMENT, timing.EXPERIMENT, plan.EXPERIMENT,
        planning.EXPERIMENT, convergence.EXPERIMENT)})
"""Experiment kind -> the :class:`~softgrasp.experiments.protocol.Experiment` that runs it
(one per :class:`~softgrasp.experiments.config.ExperimentKind`)."""


def experiment_of(config: ExperimentConfig) -> Experiment:
    """The experiment that ``config.name`` selects."""
    return EXPERIMENT_REGISTRY[ExperimentKind(config.name)]


CONFIG_FOLDER = "configs"
"""The shipped configurations: ``softgrasp/configs/*.toml``, package data, so that an installed
wheel has them too (read with :mod:`importlib.resources`)."""

RAY_HINT = "the --ray path needs Ray: pip install softgrasp[ray]"

RUN_OUTPUTS = ("tasks", "trajectories", TASK_LIST, "results.csv", "analysis.json",
               "ranking.json", "top_grasps.h5", "top_grasps.json", plan.PICKUP_DIR, "figures",
               "report.html")
"""What a run (and its report) writes besides the configuration: removed when a run directory
without any successful grasp is reset for a corrected configuration."""


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What a run left behind.

    Attributes:
        run_dir: The run directory.
        rows: One result row per task (typed, as read back from ``results.csv``).
        analysis: The experiment's analysis.
        wall_time_s: Wall time of this call [s].
        tasks_run: Tasks evaluated by this call (the others were finished earlier).
    """

    run_dir: Path
    rows: Sequence[Mapping[str, Any]]
    analysis: Analysis
    wall_time_s: float
    tasks_run: int


def shipped_configs() -> list[str]:
    """Names of the configurations shipped in the package (``softgrasp/configs/<name>.toml``)."""
    folder = resources.files("softgrasp").joinpath(CONFIG_FOLDER)
    return sorted(entry.name.removesuffix(".toml") for entry in folder.iterdir()
                  if entry.name.endswith(".toml"))


def _load_shipped(name: str) -> tuple[ExperimentConfig, str]:
    entry = resources.files("softgrasp").joinpath(CONFIG_FOLDER).joinpath(f"{name}.toml")
    with resources.as_file(entry) as path:
        return load_config(path), read_config_text(path)


def resolve_config(experiment: str | os.PathLike) -> tuple[ExperimentConfig, str]:
    """A configuration and its TOML text from a ``.toml`` path or an experiment name.

    A path that exists is read. A name is looked up as ``configs/<name>.toml`` in the working
    directory (a local override), then among the shipped configurations
    (:func:`shipped_configs`); without either, the defaults of that experiment kind are used. A
    relative ``configs/<name>.toml`` that does not exist names the shipped configuration (the
    repository's ``configs/`` moved into the package).

    Raises:
        InvalidConfigError: an unreadable or invalid file, or an unknown name.
    """
    text = str(experiment)
    if not text.strip():
        raise InvalidConfigError("no experiment given; name one of "
                                 f"{', '.join(EXPERIMENTS)} or a .toml file")
    path = Path(text)
    if path.is_file() or path.is_dir():
        source = read_config_text(path)
        return parse_config(source, str(path)), source
    shipped = shipped_configs()
    if path.suffix == ".toml":
        if path.parent == Path("configs") and path.stem in shipped:
            logger.info("%s: using the shipped configuration %s", text, path.name)
            return _load_shipped(path.stem)
        return load_config(path), ""  # raises: no such file
    local = Path.cwd() / "configs" / f"{text}.toml"
    if local.is_file():
        source = read_config_text(local)
        return parse_config(source, str(local)), source
    if text in shipped:
        return _load_shipped(text)
    if text not in EXPERIMENTS:
        raise InvalidConfigError(
            f"{text!r} is neither a .toml file nor an experiment ({', '.join(EXPERIMENTS)})"
            f" nor a shipped configuration ({', '.join(shipped)})")
    config = ExperimentConfig(name=ExperimentKind(text))
    return config, config_toml(config)


def validate_run(config: ExperimentConfig, *, assume_metres: bool = False) -> None:
    """Everything about ``config`` that can be checked before a run directory exists: the
    metric options (one synthetic evaluation), every object's mesh (read, or meshed into
    the cache, once per process; the tasks reuse it) and a plan's grasp file.

    Args:
        config: The configuration.
        assume_metres: Accept a mesh file whose size looks like a unit mistake
            (:func:`~softgrasp.io.meshes.size_problem`; ``plan --assume-metres``).

    Raises:
        InvalidConfigError: a metric option the metrics refuse, an unknown object.
        InvalidInputError: a mesh file that cannot be read or is not one solid body; a grasp
            file that cannot be read.
        InvalidMeshError: a mesh file in another unit than metres (the message has the fix).
    """
    import warnings

    from softgrasp.io.meshes import size_problem

    config.check_metric_options()
    resolutions = (config.timing.resolutions if config.name == ExperimentKind.TIMING
                   else (config.resolution,))
    for source, _ in object_sources(config):
        if config.mesh and not Path(source).is_file():
            raise InvalidConfigError(f"mesh {source!r}: no such file; give a tet mesh file "
                                     "(softgrasp mesh makes one) or leave mesh out")
        for resolution in resolutions:
            with warnings.catch_warnings():  # the size is checked below, as an error
                warnings.filterwarnings("ignore", message=".*if read as metres",
                                        category=MeshQualityWarning)
                mesh = load_mesh(source, resolution)
            # millimetres read as metres give a 40 m object: every grasp would fail
            problem = "" if assume_metres or not config.mesh else size_problem(
                mesh.rest_positions, source=source)
            if problem:
                raise InvalidMeshError(
                    f"{problem}; or convert the file first, e.g. `softgrasp mesh {source} -o "
                    f"{Path(source).stem}_m.msh --scale 0.001`")
    if config.name == ExperimentKind.PLAN and config.plan.grasps:
        from softgrasp.io.grasps import read_grasps

        read_grasps(config.plan.grasps)  # readable, with poses (N, 7)


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as error:
        raise RunDirectoryError(f"{path.parent} is not a run directory (no {path.name}); start "
                                f"one with `softgrasp run`") from error
    except (ValueError, UnicodeDecodeError) as error:
        raise RunDirectoryError(f"{path}: {what} is damaged (not valid JSON: {error})") \
            from error
    except OSError as error:
        raise RunDirectoryError(f"{path}: cannot be read ({describe_os_error(error)})") \
            from error


def _finished_statuses(run_dir: Path) -> list[str]:
    """Statuses of the task results in ``run_dir/tasks`` (empty when there are none)."""
    if not (run_dir / "tasks").is_dir():
        return []
    return [str(row.get("status")) for row in load_results(run_dir)]


def _reset(run_dir: Path) -> None:
    """Remove a failed run's outputs (the caller holds the lock)."""
    import shutil

    for name in RUN_OUTPUTS:
        path = run_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def prepare_run_dir(config: ExperimentConfig, run_dir: str | os.PathLike,
                    config_text: str | None = None) -> Path:
    """Create (or check, when resuming) the run directory and write its provenance files.

    The caller should hold the directory's lock (:func:`run_experiment` does). Temporary files
    of killed writers are removed.

    Raises:
        InvalidConfigError: ``run_dir`` holds successful grasps of a different simulation
            configuration.
        RunDirectoryError: a damaged run directory (garbage ``config.json`` beside finished
            grasps, ``tasks`` a file, an unreadable task result).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    remove_temporaries(run_dir)
    tasks = run_dir / "tasks"
    if tasks.exists() and not tasks.is_dir():
        raise RunDirectoryError(f"{tasks} is a file, not a folder: {run_dir} is damaged or not "
                                f"a softgrasp run directory; move the file away or pick another "
                                f"--out-dir")
    existing = run_dir / "config.json"
    resumed = False  # finished grasps stay in the directory
    if existing.exists():
        statuses = _finished_statuses(run_dir)
        successful = statuses.count(TaskStatus.OK)
        try:
            previous = config_from_dict(_read_json(existing, "the run's configuration"))
            same = previous.simulation_dict() == config.simulation_dict()
        except (RunDirectoryError, InvalidConfigError) as error:
            if successful:
                raise RunDirectoryError(
                    f"{error}; it describes the {successful} successful grasps in {tasks}: "
                    f"restore it, or pick another --out-dir") from error
            same = False
        if not same and successful:
            raise RunConfigMismatchError(
                f"{run_dir} holds {successful} successful grasps of a different configuration "
                f"(simulation settings differ; analysis settings and workers may change); "
                f"pick another --out-dir or delete it")
        if not same:
            if statuses:
                logger.warning("%s: resetting a run whose %d grasps all failed, for the new "
                               "configuration", run_dir, len(statuses))
            _reset(run_dir)
        resumed = same and bool(statuses)
    tasks.mkdir(exist_ok=True)
    if config_text is None and (run_dir / "config.toml").exists():
        config_text = (run_dir / "config.toml").read_text(encoding="utf-8", errors="replace")
    write_text_atomic(run_dir / "config.toml", config_text or config_toml(config))
    write_text_atomic(run_dir / "config.json", config_json(config) + "\n")
    write_json_atomic(run_dir / "environment.json", _resumed_environment(run_dir, resumed))
    return run_dir


def _resumed_environment(run_dir: Path, resumed: bool) -> dict[str, Any]:
    """This process's environment, plus ``earlier_revisions``: when ``resumed`` (finished
    grasps stay in the directory), the git revisions of the run's earlier sessions (a resume
    under other code), oldest first. Each grasp's row also carries the revision it was
    computed with."""
    env = environment()
    path = run_dir / "environment.json"
    if not resumed or not path.exists():
        return env
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        previous = {}  # damaged provenance: nothing to carry over, the rows keep theirs
    earlier = [str(r) for r in previous.get("earlier_revisions", []) if r]
    revision = previous.get("git_revision")
    if revision and revision != env["git_revision"]:
        logger.warning("%s: resuming a run made at revision %s with revision %s; each grasp's "
                       "row records the revision it was computed with (git_revision)", run_dir,
                       revision, env["git_revision"])
        if revision not in earlier:
            earlier.append(str(revision))
    if earlier:
        env["earlier_revisions"] = earlier
    return env


def run_tasks_ray(tasks: Sequence[Task[Any]], evaluate: Evaluate,
                  run_dir: str | os.PathLike, *, address: str, progress: bool = True
                  ) -> list[dict[str, Any]]:
    """:func:`~softgrasp.experiments.runner.run_tasks` on a Ray cluster (``address``: ``auto``,
    ``local`` or ``ray://host:port``): the same resume rule, statuses and task files.

    ``local`` starts a Ray instance on this machine whose workers get this process's
    ``sys.path``; on a cluster, softgrasp (and ``evaluate``'s module) must be installed on every
    node. A Ray instance already initialised by the caller is used and left running.

    Raises:
        InvalidConfigError: Ray is not installed.
    """
    try:
        import ray
    except ImportError as error:
        raise InvalidConfigError(RAY_HINT) from error
    from tqdm.auto import tqdm

    run_dir = Path(run_dir)
    todo = [t for t in tasks if not task_path(run_dir, t.task_id).exists()]
    started_here = not ray.is_initialized()
    if started_here and address == "local":  # workers import what this process imports
        path = os.pathsep.join(p for p in sys.path if p)
        ray.init(log_to_driver=False, include_dashboard=False,
                 runtime_env={"env_vars": {"PYTHONPATH": path}})
    elif started_here:  # a cluster: softgrasp must be installed on its nodes
        ray.init(address=address, log_to_driver=False)
    remote = ray.remote(_run_one)
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc="grasps (ray)",
               unit="task", disable=not progress)
    try:
        pending = [remote.remote(evaluate, task) for task in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                row = ray.get(ref)
                write_json_atomic(task_path(run_dir, row["task_id"]), row)
                bar.update(1)
    finally:
        bar.close()
        if started_here:
            ray.shutdown()
    return load_results(run_dir, [t.task_id for t in tasks])


def run_config(run_dir: str | os.PathLike) -> ExperimentConfig:
    """The resolved configuration a run directory was made with (its ``config.json``).

    Raises:
        RunDirectoryError: no or a damaged ``config.json``.
    """
    path = Path(run_dir) / "config.json"
    data = _read_json(path, "the run's configuration")
    try:
        return config_from_dict(data)
    except (InvalidConfigError, TypeError, AttributeError) as error:
        raise RunDirectoryError(f"{path}: not a softgrasp configuration ({error})") from error


_run_config = run_config  # the old private name


def check_run_files(run_dir: str | os.PathLike) -> None:
    """Check the JSON files a report reads (``config.json``, ``environment.json``).

    Raises:
        RunDirectoryError: naming the damaged file.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirectoryError(f"{run_dir}: no such run directory")
    run_config(run_dir)
    if (run_dir / "environment.json").exists():
        env = _read_json(run_dir / "environment.json", "the run's environment record")
        if not isinstance(env, dict):
            raise RunDirectoryError(f"{run_dir / 'environment.json'}: is damaged (not a JSON "
                                    f"object)")


def analyse_run(run_dir: str | os.PathLike, config: ExperimentConfig | None = None) -> Analysis:
    """(Re)build ``analysis.json`` of a run from its ``results.csv``."""
    run_dir = Path(run_dir)
    with locked_folder(run_dir, create=False):
        return _analyse_locked(run_dir, config)


def _analyse_locked(run_dir: Path, config: ExperimentConfig | None) -> Analysis:
    config = run_config(run_dir) if config is None else config
    rows = read_results(run_dir)
    if not rows:
        raise RunDirectoryError(f"{run_dir / 'results.csv'} has no rows; finish the run with "
                                f"`softgrasp run`, or table a stopped one with `softgrasp "
                                f"report --partial`")
    analysis = experiment_of(config).analyse(rows, config)
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    return analysis


def _write_results(run_dir: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    first = ["task_id", "status", "message", "object", "grasp_index"]
    columns = list(dict.fromkeys(first + [k for row in rows for k in row]))
    write_csv(run_dir / "results.csv", rows, columns)


SNAPSHOT_FILES = ("config.json", "config.toml", "environment.json", TASK_LIST)
"""A run's definition, copied whole by :func:`snapshot_run` (the finished task results too)."""


def snapshot_run(run_dir: str | os.PathLike, destination: str | os.PathLike
                 ) -> tuple[int, int]:
    """Copy a run's definition and the grasps it has finished so far into ``destination`` (a
    new or empty folder) and table them there, as :func:`tabulate_finished` would: for a run
    still in progress, whose lock :func:`tabulate_finished` cannot take. The run is only read.

    Task results are written under a temporary name and renamed (``softgrasp._files``), so
    every result copied is whole; one being written at that moment is left for the next
    snapshot. Trajectories are not copied (the report works without them). Returns
    (finished, total) of the copy.

    Raises:
        RunDirectoryError: ``run_dir`` is not a run directory, no grasp has finished, or
            ``destination`` is not empty, is ``run_dir`` or lies inside it.
        OutputPathError: ``destination`` cannot be written.
    """
    import shutil

    source, target = Path(run_dir), Path(destination)
    _check_run_definition(source)
    inside = target.resolve()
    if inside == source.resolve() or source.resolve() in inside.parents:
        raise RunDirectoryError(f"snapshot folder {target} lies in the run directory {source}; "
                                "pick a folder outside it")
    check_output_dir(target, option="snapshot folder")
    if target.is_dir() and any(target.iterdir()):
        raise RunDirectoryError(f"snapshot folder {target} is not empty: a snapshot goes into "
                                "a new folder (it would mix with what is there); pick another "
                                "or delete it")
    ids = [task.task_id for task in read_task_list(source)]
    copies = [(source / name, target / name) for name in SNAPSHOT_FILES
              if (source / name).is_file()]
    # Finished results only: a final name is a complete file.
    copies += [(task_path(source, i), task_path(target, i)) for i in ids
               if task_path(source, i).is_file()]
    try:
        (target / "tasks").mkdir(parents=True, exist_ok=True)
        for origin, copy in copies:
            shutil.copyfile(origin, copy)
    except OSError as error:
        raise OutputPathError(f"snapshot of {source} into {target} failed "
                              f"({describe_os_error(error)}); free space or pick another "
                              "folder") from error
    return tabulate_finished(target, snapshot_of=source)


def tabulate_finished(run_dir: str | os.PathLike, *, snapshot_of: str | os.PathLike | None = None
                      ) -> tuple[int, int]:
    """Table and analysis of the grasps finished so far, for a run that was stopped:
    ``results.csv`` and ``analysis.json`` from ``tasks/*.json``, in task order. A run still in
    progress holds the directory's lock, so this waits for no one: it is an error then.

    A partial analysis says so in its summary (``tasks_finished``, ``tasks_total``) and in its
    first paragraph. Resuming the run later rewrites both files. Returns (finished, total).
    ``snapshot_of``: the run directory this one is a copy of (:func:`snapshot_run`), named in
    that paragraph.
    """
    run_dir = Path(run_dir)
    with locked_folder(run_dir, create=False):
        return _tabulate_locked(run_dir, None if snapshot_of is None else Path(snapshot_of))


def _check_run_definition(run_dir: Path) -> None:
    """``run_dir`` has a configuration and a task list (else RunDirectoryError)."""
    if not (run_dir / "config.json").exists() or not (run_dir / TASK_LIST).exists():
        raise RunDirectoryError(f"{run_dir} is not a run directory (no config.json and "
                                f"{TASK_LIST}); start it with `softgrasp run`")


def _tabulate_locked(run_dir: Path, snapshot_of: Path | None = None) -> tuple[int, int]:
    _check_run_definition(run_dir)
    config = run_config(run_dir)
    ids = [task.task_id for task in read_task_list(run_dir)]
    rows = load_results(run_dir, ids)
    if not rows:
        raise RunDirectoryError(f"{run_dir}: no grasp has finished yet")
    _write_results(run_dir, rows)
    analysis = experiment_of(config).analyse(read_results(run_dir), config)
    if len(rows) < len(ids):
        note = (f"Partial run: {len(rows)} of {len(ids)} grasps had finished when this table "
                "was made; `softgrasp run` with the same configuration and run directory "
                "finishes the rest.")
        if snapshot_of is not None:
            note = (f"Snapshot of the run directory {snapshot_of} taken at "
                    f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}: {len(rows)} of {len(ids)} grasps "
                    "had finished; the run itself is not changed by it (it goes on, or "
                    "`softgrasp run` resumes it there).")
        analysis = dataclasses.replace(
            analysis, summary={**analysis.summary, "tasks_finished": len(rows),
                               "tasks_total": len(ids)},
            paragraphs=(note, *analysis.paragraphs))
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    return len(rows), len(ids)


def run_experiment(config: ExperimentConfig, out_dir: str | os.PathLike, *,
                   config_text: str | None = None, ray_address: str | None = None,
                   evaluate: Evaluate = evaluate_grasp, progress: bool = True,
                   assume_metres: bool = False) -> RunResult:
    """Run (or resume) an experiment into ``out_dir`` and analyse it.

    Args:
        config: The resolved configuration; ``config.name`` picks the experiment.
        out_dir: The run directory.
        config_text: The TOML as given (written as ``config.toml``).
        ray_address: Run the tasks with Ray at this address instead of local processes.
        evaluate: The per-task function (tests pass a fake); must be picklable for workers > 1.
        progress: Show a progress bar with the time left.
        assume_metres: Accept a mesh file whose size looks like a unit mistake
            (:func:`validate_run`).
    """
    start = time.perf_counter()
    experiment = experiment_of(config)
    run_dir = check_output_dir(out_dir, option="run directory")
    validate_run(config, assume_metres=assume_metres)
    created = not run_dir.exists()
    with locked_folder(run_dir):
        try:
            return _run_locked(config, experiment, run_dir, start, config_text=config_text,
                               ray_address=ray_address, evaluate=evaluate, progress=progress)
        except BaseException as error:
            if created and not isinstance(error, RunFailedError) and \
                    not _has_task_results(run_dir):
                _remove_created(run_dir)
            raise


def _has_task_results(run_dir: Path) -> bool:
    folder = run_dir / "tasks"
    return folder.is_dir() and any(p.suffix == ".json" and not p.name.startswith(".")
                                   for p in folder.iterdir())


def _remove_created(run_dir: Path) -> None:
    """Remove a run directory this call created and that holds no result (a failed start)."""
    import shutil

    shutil.rmtree(run_dir, ignore_errors=True)


def _run_locked(config: ExperimentConfig, experiment: Experiment, run_dir: Path, start: float,
                *, config_text: str | None, ray_address: str | None, evaluate: Evaluate,
                progress: bool) -> RunResult:
    prepare_run_dir(config, run_dir, config_text)
    tasks: list[Task[GraspPayload]] = experiment.build_tasks(config, run_dir)
    if not tasks:
        raise InvalidConfigError(f"{config.name}: no grasp candidates were found on the "
                                 "objects; check the meshes and metrics.friction")
    write_task_list(run_dir, tasks)
    todo = sum(not task_path(run_dir, t.task_id).exists() for t in tasks)
    logger.info("%s: %d tasks, %d to run, in %s", config.name, len(tasks), todo, run_dir)
    if ray_address:
        rows = run_tasks_ray(tasks, evaluate, run_dir, address=ray_address, progress=progress)
    else:
        rows = run_tasks(tasks, evaluate, run_dir, workers=min(config.worker_count,
                                                               max(1, todo)),
                         progress=progress, description=config.name)
    _write_results(run_dir, rows)
    if rows and not any(row.get("status") == TaskStatus.OK for row in rows):
        for stale in ("analysis.json", "ranking.json", "top_grasps.h5", "top_grasps.json"):
            (run_dir / stale).unlink(missing_ok=True)
        counts: dict[str, int] = {}
        for row in rows:
            counts[str(row.get("status"))] = counts.get(str(row.get("status")), 0) + 1
        first = rows[0]
        raise RunFailedError(
            f"every grasp failed ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}; "
            f"first: {first['task_id']}: {str(first.get('message', ''))[:200]}); the rows are "
            f"in {run_dir / 'results.csv'}")
    typed = read_results(run_dir)
    analysis = experiment.analyse(typed, config)
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    experiment.finish(run_dir, typed, config)
    return RunResult(run_dir, typed, analysis, time.perf_counter() - start, todo)
