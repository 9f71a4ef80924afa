"""What an experiment implements so that :func:`~softgrasp.experiments.run.run_experiment` can
run it: the :class:`Experiment` protocol.

A run is: the configuration is checked, ``build_tasks`` lists the grasp tasks (written to
``tasks.json``), the runner evaluates the unfinished ones (``tasks/<id>.json``, then
``results.csv``), ``analyse`` turns the typed rows into an
:class:`~softgrasp.experiments.results.Analysis` (``analysis.json``), and ``finish`` writes
whatever else the experiment produces (a plan's ranking and grasp files). Each experiment
module defines one implementation (``EXPERIMENT``), registered by its
:class:`~softgrasp.experiments.config.ExperimentKind` in
:data:`softgrasp.experiments.run.EXPERIMENT_REGISTRY`; ``CONTRIBUTING.md`` says how to add one.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from softgrasp.experiments.config import ExperimentConfig, ExperimentKind
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.results import Analysis
from softgrasp.experiments.runner import Task

Rows = Sequence[Mapping[str, Any]]
"""Result rows as read back from ``results.csv`` (typed: numbers, booleans, lists)."""


@runtime_checkable
class Experiment(Protocol):
    """An experiment ``softgrasp run`` can run."""

    @property
    def kind(self) -> ExperimentKind:
        """The configuration ``name`` that selects it."""
        ...

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        """The run's grasp tasks, with unique, stable ids (a resumed run must get the same
        list from the same configuration)."""
        ...

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        """Tables, stated parameters and figure specifications from the typed result rows
        (every task's row, successful or not)."""
        ...

    def finish(self, run_dir: Path, rows: Rows, config: ExperimentConfig) -> Mapping[str, Path]:
        """Further outputs after ``analysis.json`` is written; returns name -> path of what it
        wrote (empty when nothing)."""
        ...


class GraspExperiment:
    """Base of the experiments: no outputs besides the analysis (``finish`` writes nothing).

    Subclasses set :attr:`kind` and define ``build_tasks`` and ``analyse``."""

    kind: ExperimentKind

    def finish(self, run_dir: Path, rows: Rows, config: ExperimentConfig) -> Mapping[str, Path]:
        """Nothing to add."""
        return {}
