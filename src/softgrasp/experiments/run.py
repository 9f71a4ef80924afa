"""One run directory per experiment (``style-guide.md`` §4.7), resumable.

``run_experiment(config, out_dir)`` writes::

    out_dir/
      config.toml        the configuration as given (or as resolved, when built from a name)
      config.json        every resolved value
      environment.json   Python, library versions, git revision, CPU count
      tasks/*.json       one atomic result per grasp (the runner's resume state)
      trajectories/*.h5  one trajectory per grasp
      results.csv        one row per task (ok or not), unit-suffixed columns
      analysis.json      the experiment's tables, stated parameters and figure specifications
      (plan only) ranking.json, top_grasps.h5, top_grasps.json

Figures and ``report.html`` are drawn from these files by the presentation layer
(``softgrasp report RUN_DIR``, :mod:`softgrasp.cli._report`), since ``experiments`` must not
import ``plotting``; ``softgrasp run`` does both. Restarting with the same configuration resumes:
finished grasps are skipped. A different configuration in an existing run directory is an error.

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
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Any

from softgrasp._files import write_text_atomic
from softgrasp.errors import InvalidConfigError
from softgrasp.experiments import force_sweep, monotonicity, plan, planning, timing
from softgrasp.experiments.config import (
    ExperimentConfig,
    config_from_dict,
    config_json,
    config_toml,
    load_config,
)
from softgrasp.experiments.evaluate import evaluate_grasp
from softgrasp.experiments.provenance import environment
from softgrasp.experiments.results import Analysis, read_results
from softgrasp.experiments.runner import (
    Task,
    _run_one,
    load_results,
    run_tasks,
    task_path,
    write_json_atomic,
)
from softgrasp.experiments.table import write_csv

logger = logging.getLogger(__name__)

EXPERIMENT_MODULES: dict[str, ModuleType] = {
    "monotonicity": monotonicity, "force_sweep": force_sweep, "timing": timing, "plan": plan,
    "planning": planning}
"""Experiment kind -> module with ``build_tasks(config, run_dir)`` and ``analyse(rows, config)``
(and optionally ``finish(run_dir, rows, config)``)."""

CONFIG_FOLDER = "configs"
"""The shipped configurations: ``softgrasp/configs/*.toml``, package data, so that an installed
wheel has them too (read with :mod:`importlib.resources`)."""

RAY_HINT = "the --ray path needs Ray: pip install softgrasp[ray]"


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
        return load_config(path), path.read_text()


def resolve_config(experiment: str | os.PathLike) -> tuple[ExperimentConfig, str]:
    """A configuration and its TOML text from a ``.toml`` path or an experiment name.

    A path that exists is read. A name is looked up as ``configs/<name>.toml`` in the working
    directory (a local override), then among the shipped configurations
    (:func:`shipped_configs`); without either, the defaults of that experiment kind are used. A
    relative ``configs/<name>.toml`` that does not exist names the shipped configuration (the
    repository's ``configs/`` moved into the package).
    """
    text = str(experiment)
    path = Path(text)
    if path.is_file():
        return load_config(path), path.read_text()
    shipped = shipped_configs()
    if path.suffix == ".toml":
        if path.parent == Path("configs") and path.stem in shipped:
            logger.info("%s: using the shipped configuration %s", text, path.name)
            return _load_shipped(path.stem)
        return load_config(path), ""  # raises: no such file
    local = Path.cwd() / "configs" / f"{text}.toml"
    if local.is_file():
        return load_config(local), local.read_text()
    if text in shipped:
        return _load_shipped(text)
    if text not in EXPERIMENT_MODULES:
        raise InvalidConfigError(
            f"{text!r} is neither a .toml file nor an experiment ({', '.join(EXPERIMENT_MODULES)})"
            f" nor a shipped configuration ({', '.join(shipped)})")
    config = ExperimentConfig(name=text)
    return config, config_toml(config)


def prepare_run_dir(config: ExperimentConfig, run_dir: str | os.PathLike,
                    config_text: str | None = None) -> Path:
    """Create (or check, when resuming) the run directory and write its provenance files.

    Raises:
        InvalidConfigError: ``run_dir`` holds a run of a different configuration.
    """
    run_dir = Path(run_dir)
    resolved = config_json(config)
    existing = run_dir / "config.json"
    if existing.exists():
        previous = config_from_dict(json.loads(existing.read_text()))
        if config_json(previous) != resolved:
            raise InvalidConfigError(
                f"{run_dir} holds a run with a different configuration; pick another --out-dir "
                f"or delete it")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "tasks").mkdir(exist_ok=True)
    if config_text is None and (run_dir / "config.toml").exists():
        config_text = (run_dir / "config.toml").read_text()
    write_text_atomic(run_dir / "config.toml", config_text or config_toml(config))
    write_text_atomic(run_dir / "config.json", resolved + "\n")
    write_json_atomic(run_dir / "environment.json", environment())
    return run_dir


def run_tasks_ray(tasks: Sequence[Task], evaluate: Callable[[Task], Mapping[str, Any]],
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


def _run_config(run_dir: Path) -> ExperimentConfig:
    """The resolved configuration a run directory was made with."""
    return config_from_dict(json.loads((run_dir / "config.json").read_text()))


def analyse_run(run_dir: str | os.PathLike, config: ExperimentConfig | None = None) -> Analysis:
    """(Re)build ``analysis.json`` of a run from its ``results.csv``."""
    run_dir = Path(run_dir)
    config = _run_config(run_dir) if config is None else config
    rows = read_results(run_dir)
    analysis = EXPERIMENT_MODULES[config.name].analyse(rows, config)
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    return analysis


def _write_results(run_dir: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    first = ["task_id", "status", "message", "object", "grasp_index"]
    columns = list(dict.fromkeys(first + [k for row in rows for k in row]))
    write_csv(run_dir / "results.csv", rows, columns)


def tabulate_finished(run_dir: str | os.PathLike) -> tuple[int, int]:
    """Table and analysis of the grasps finished so far, for a run that was stopped (or is
    still running): ``results.csv`` and ``analysis.json`` from ``tasks/*.json``, in task order.

    A partial analysis says so in its summary (``tasks_finished``, ``tasks_total``) and in its
    first paragraph. Resuming the run later rewrites both files. Returns (finished, total).
    """
    run_dir = Path(run_dir)
    try:
        ids = [t["task_id"] for t in json.loads((run_dir / "tasks.json").read_text())]
        config = _run_config(run_dir)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise InvalidConfigError(f"{run_dir} is not a run directory ({error}); start it with "
                                 "`softgrasp run`") from error
    rows = load_results(run_dir, ids)
    if not rows:
        raise InvalidConfigError(f"{run_dir}: no grasp has finished yet")
    _write_results(run_dir, rows)
    analysis = EXPERIMENT_MODULES[config.name].analyse(read_results(run_dir), config)
    if len(rows) < len(ids):
        analysis = dataclasses.replace(
            analysis, summary={**analysis.summary, "tasks_finished": len(rows),
                               "tasks_total": len(ids)},
            paragraphs=(f"Partial run: {len(rows)} of {len(ids)} grasps had finished when "
                        "this table was made; `softgrasp run` with the same configuration "
                        "and run directory finishes the rest.", *analysis.paragraphs))
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    return len(rows), len(ids)


def run_experiment(config: ExperimentConfig, out_dir: str | os.PathLike, *,
                   config_text: str | None = None, ray_address: str | None = None,
                   evaluate: Callable[[Task], Mapping[str, Any]] = evaluate_grasp,
                   progress: bool = True) -> RunResult:
    """Run (or resume) an experiment into ``out_dir`` and analyse it.

    Args:
        config: The resolved configuration; ``config.name`` picks the experiment.
        out_dir: The run directory.
        config_text: The TOML as given (written as ``config.toml``).
        ray_address: Run the tasks with Ray at this address instead of local processes.
        evaluate: The per-task function (tests pass a fake); must be picklable for workers > 1.
        progress: Show a progress bar with the time left.
    """
    start = time.perf_counter()
    module = EXPERIMENT_MODULES[config.name]
    run_dir = prepare_run_dir(config, out_dir, config_text)
    tasks = module.build_tasks(config, run_dir)
    write_json_atomic(run_dir / "tasks.json", [{"task_id": t.task_id, **t.payload}
                                               for t in tasks])
    todo = sum(not task_path(run_dir, t.task_id).exists() for t in tasks)
    logger.info("%s: %d tasks, %d to run, in %s", config.name, len(tasks), todo, run_dir)
    if ray_address:
        rows = run_tasks_ray(tasks, evaluate, run_dir, address=ray_address, progress=progress)
    else:
        rows = run_tasks(tasks, evaluate, run_dir, workers=min(config.worker_count,
                                                               max(1, todo)),
                         progress=progress, description=config.name)
    _write_results(run_dir, rows)
    typed = read_results(run_dir)
    analysis = module.analyse(typed, config)
    write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    if hasattr(module, "finish"):
        module.finish(run_dir, typed, config)
    return RunResult(run_dir, typed, analysis, time.perf_counter() - start, todo)
