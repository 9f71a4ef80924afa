"""Per-grasp evaluation: squeeze, metrics at the target force, optional shake ground truth.

Everything here is module-level and picklable, so :func:`softgrasp.experiments.runner.run_tasks`
(process pool) and the Ray path can ship it to workers. A task's payload is a
:class:`~softgrasp.experiments.payload.GraspPayload` built by :func:`grasp_payload`;
:func:`evaluate_grasp` turns it into one flat result row whose column names carry their budget
and units (``q_sec_bf_n``, ``volume_b1_n6``, ``linear_instability_m_s2``, ...).

Per grasp:

1. the mesh (a built-in object at a resolution, or a tet mesh file; cached per process), the
   :class:`~softgrasp.fem.Material` and the :class:`~softgrasp.sim.scene.Grasp`;
2. the squeeze to the target total force (DefGraspSim's F* unless given) in ``steps`` load steps,
   or through explicit force levels (a force sweep), with the ground truth (shake) when enabled;
3. metrics of every load step with the configured budget (the default BF), the paper's B1 and,
   if enabled, B3, so a row carries the whole curve (``curve_*`` columns, for protocol P1 and
   the force sweeps) and the values at the frame where the total squeeze force first reaches
   the target (protocol P2). Every metric column names its budget (:func:`metric_column`);
   ``docs/metrics.md`` defines them;
4. the trajectory saved (atomically) to ``run_dir/trajectories/<task_id>.h5``.

The simulation is a parameter (``simulate``), so orchestration tests pass a fake and the ground
truth can be swapped; :func:`default_simulate` uses :mod:`softgrasp.sim.shake` when it exists.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import logging
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from softgrasp._version import __version__
from softgrasp.constants import (
    DIRECTION_COUNT,
    GRAVITY,
    SHAKE_MAX_ACCELERATION,
    SHAKE_RELATIVE_RESOLUTION,
    SHAKE_RESOLUTION,
    SHAKE_TIME_STEP,
)
from softgrasp.errors import ContactDataWarning, InvalidConfigError
from softgrasp.experiments.budget_columns import curve_columns, metric_columns
from softgrasp.experiments.config import ExperimentConfig
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.provenance import source_revision
from softgrasp.experiments.runner import Task
from softgrasp.fem.material import Material
from softgrasp.geometry.mesh import TetMesh
from softgrasp.ground_truth import is_censored

logger = logging.getLogger(__name__)


class GroundTruth(Protocol):
    """What the shake returns (:class:`softgrasp.sim.shake.ShakeResult`'s fields used here)."""

    failure_accelerations: Any
    mean: float
    minimum: float
    pickup_success: bool
    statuses: Sequence[str]
    cpu_time_s: float


Simulate = Callable[..., tuple[Any, GroundTruth | None]]
"""``simulate(mesh, material, grasp, *, target_force, steps, levels, settings, shake,
max_acceleration, resolution, relative_resolution, criterion, time_step, ladder, callback,
settle_cache) -> (Trajectory, ShakeResult | None)``; ``callback`` is called after every
squeeze load step (it times the end of the squeeze); ``settle_cache`` is the run's folder of
settled objects (:func:`settled_object`) or None."""

SETTLE_DIR = "settled"
"""Sub-folder of a run directory with the objects' rest states (one file per object)."""

_SETTLED: dict[str, Any] = {}
"""This process's settled objects (or the error their settle raised), by settle key."""


def settled_object(mesh: TetMesh, material: Material, settings: Any = None,
                   cache_dir: str | os.PathLike | None = None) -> Any:
    """The object's rest state on the platform, computed once per object and reused by every
    grasp on it (``docs/engine.md#settle``).

    Looked up in this process, then in ``cache_dir`` (a file per object, written atomically, so
    the workers of a run share it and a resumed run reuses it), else computed with
    :func:`softgrasp.sim.protocols.settle` and stored in both. A settle that fails raises its
    :class:`~softgrasp.errors.SolverDivergedError` for every grasp of the object, without being
    recomputed in this process.

    Args:
        mesh, material: The object.
        settings: :class:`~softgrasp.sim.settings.SolverSettings` (default ones).
        cache_dir: The run's folder of settled objects, or None (this process only).
    """
    from softgrasp.sim.protocols import Settled, settle, settle_key
    from softgrasp.sim.settings import SolverSettings

    settings = SolverSettings() if settings is None else settings
    key = settle_key(mesh, material, settings.model_settings)
    found = _SETTLED.get(key)
    if isinstance(found, Exception):
        raise found
    if found is not None:
        return found
    path = None if not cache_dir else Path(cache_dir) / f"{key[:32]}.npz"
    if path is not None and path.exists():
        with np.load(path) as data:
            if str(data["key"]) == key:
                found = Settled(data["positions"], key, int(data["iterations"]),
                                float(data["residual"]), float(data["wall_time_s"]))
    if found is None:
        from softgrasp.errors import SolverDivergedError

        try:
            found = settle(mesh, material, settings=settings.model_settings,
                           options=settings.solve_options)
        except SolverDivergedError as error:
            _SETTLED[key] = error
            raise
        logger.info("settled %d vertices in %d Newton iterations (%.2f s)", mesh.vertex_count,
                    found.iterations, found.wall_time)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
            np.savez(temporary, positions=found.positions, key=key, iterations=found.iterations,
                     residual=found.residual, wall_time_s=found.wall_time)
            os.replace(temporary, path)
    if len(_SETTLED) >= 16:
        _SETTLED.pop(next(iter(_SETTLED)))
    _SETTLED[key] = found
    return found


def default_simulate(mesh: TetMesh, material: Material, grasp: Any, *,
                     target_force: float | None, steps: int, levels: Sequence[float] | None,
                     settings: Any = None, shake: bool = False,
                     max_acceleration: float = SHAKE_MAX_ACCELERATION,
                     resolution: float = SHAKE_RESOLUTION,
                     relative_resolution: float = SHAKE_RELATIVE_RESOLUTION,
                     criterion: str = "slip-onset", time_step: float = SHAKE_TIME_STEP,
                     ladder: Sequence[float] = (), callback: Callable | None = None,
                     settle_cache: str | os.PathLike | None = None
                     ) -> tuple[Any, GroundTruth | None]:
    """The simulator: :func:`~softgrasp.sim.protocols.simulate_squeeze`, or, with ``shake``,
    :func:`softgrasp.sim.shake.simulate_grasp_test` (squeeze, then DefGraspSim's shake), both
    from the object's rest state (:func:`settled_object`, once per object).

    Raises:
        InvalidConfigError: ``shake`` with explicit force levels, or when
            :mod:`softgrasp.sim.shake` is not available.
    """
    from softgrasp.sim.threads import configure_threads

    configure_threads()  # in every worker process: reproducible numbers (docs/engine.md#threads)
    if not shake:
        from softgrasp.sim.protocols import simulate_squeeze

        settled = settled_object(mesh, material, settings, settle_cache)
        return simulate_squeeze(mesh, material, grasp, target_force=target_force, steps=steps,
                                levels=levels, settings=settings, callback=callback,
                                settled=settled), None
    if levels:
        raise InvalidConfigError("the shake ground truth needs a target force and steps, not "
                                 "explicit squeeze.force_levels; set shake.enabled = false")
    try:
        from softgrasp.sim.shake import simulate_grasp_test
    except ImportError as error:
        raise InvalidConfigError(
            "the shake ground truth needs softgrasp.sim.shake, which is not available "
            f"({error}); set shake.enabled = false (or --no-shake)") from error
    return simulate_grasp_test(mesh, material, grasp, target_force=target_force, steps=steps,
                               settings=settings, shake=True, max_acceleration=max_acceleration,
                               resolution=resolution, relative_resolution=relative_resolution,
                               criterion=criterion, time_step=time_step, ladder=ladder,
                               callback=callback,
                               settled=settled_object(mesh, material, settings, settle_cache))


@functools.lru_cache(maxsize=8)
def load_mesh(source: str, resolution: str = "coarse") -> TetMesh:
    """A built-in object (by name) at ``resolution``, or a tet mesh file; cached per process."""
    from softgrasp.objects import list_objects, load_object

    if source in list_objects() and not Path(source).exists():
        return load_object(source, resolution)
    from softgrasp.io.meshes import read_tet_mesh

    return read_tet_mesh(source)


def evaluation_settings(metrics: Any) -> Any:
    """The solver settings of every grasp evaluation (and of the settle its candidates are
    sampled on, so that both find the same settled object): the metrics' friction."""
    from softgrasp.sim.settings import SolverSettings

    return SolverSettings(friction=metrics.friction)


def _rest_shape(mesh: TetMesh, config: ExperimentConfig, run_dir: str | os.PathLike | None,
                name: str) -> TetMesh:
    """``mesh`` with the positions of its rest state on the platform (as the grasps will see
    it), or ``mesh`` itself when the settle fails (every grasp then records that failure)."""
    from softgrasp.errors import SolverDivergedError

    material = Material(**dataclasses.asdict(config.material))
    settings = evaluation_settings(config.metrics)
    try:
        settled = settled_object(mesh, material, settings,
                                 None if run_dir is None else Path(run_dir) / SETTLE_DIR)
    except SolverDivergedError as error:
        logger.warning("%s: candidates sampled on the mesh as read (the settle failed: %s)",
                       name, error)
        return mesh
    return dataclasses.replace(mesh, rest_positions=settled.positions)


def object_seed(seed: int, object_index: int) -> int:
    """The sampler seed of object ``object_index``: one independent stream per object."""
    state = np.random.SeedSequence([int(seed), int(object_index)]).generate_state(1)
    return int(state[0])


def grasp_payload(config: ExperimentConfig, *, source: str, resolution: str, grasp_index: int,
                  pose: Sequence[float], sampler_seed: int, run_dir: str | os.PathLike | None,
                  task_id: str, object_name: str | None = None) -> GraspPayload:
    """The payload of one grasp task.

    Args:
        config: The experiment configuration (material, squeeze, metrics, shake sections).
        source: Built-in object name or tet mesh path.
        resolution: Built-in mesh resolution.
        grasp_index: Index of the grasp among the object's candidates.
        pose: DefGraspSim pose [px, py, pz, qw, qx, qy, qz] [m].
        sampler_seed: Seed the candidates were sampled with (recorded in the row).
        run_dir: Run directory (trajectories go to ``run_dir/trajectories``, the objects'
            rest states to ``run_dir/settled``); None: not saved.
        task_id: The task id (names the trajectory file).
        object_name: Name in the tables (default: ``source``'s stem).
    """
    trajectory = ""
    if run_dir is not None and config.save_trajectories:
        trajectory = str(Path(run_dir) / "trajectories" / f"{task_id}.h5")
    return GraspPayload(
        source=str(source), object=object_name or Path(str(source)).stem,
        resolution=resolution, grasp_index=int(grasp_index), pose=tuple(float(v) for v in pose),
        sampler_seed=int(sampler_seed), material=config.material, squeeze=config.squeeze,
        metrics=config.metrics, shake=config.shake, trajectory_path=trajectory,
        settle_cache="" if run_dir is None else str(Path(run_dir) / SETTLE_DIR))


def _target_frame(applied: np.ndarray, target: float) -> int | None:
    """First load step whose total squeeze force reaches ``target`` [N] (relative 1e-9)."""
    reached = np.flatnonzero(applied >= target * (1 - 1e-9))
    return int(reached[0]) if reached.size else None


def _float(value: Any) -> Any:
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    return float(value)


def evaluate_grasp(task: Task[GraspPayload], *, simulate: Simulate | None = None
                   ) -> dict[str, Any]:
    """Evaluate one grasp task (see the module docstring); the runner's ``evaluate``.

    Args:
        task: A task whose payload came from :func:`grasp_payload`.
        simulate: The simulation (default :func:`default_simulate`); tests pass a fake.

    Returns:
        One flat row: identifiers and seeds, ``vertex_count``, the target and reached force,
        metrics at the target frame (:func:`metric_columns`: ``epsilon_bf_n``,
        ``volume_bf_n6``, ``q_sec_bf_n``, ``q_dir_bf_n``, their uncapped variants, the same with
        ``_b1_``, the B3 ones, ``q_sec_<budget>_over_weight``; ``radial_load_00_n``..``15`` of
        the configured budget), the damage measures at the target frame
        (``peak_von_mises_pa``, ``mean_von_mises_pa``, ``max_deformation_m``,
        ``mean_deformation_m``, ``strain_energy_j``; :mod:`softgrasp.metrics.damage`), the
        squeeze at the target frame (``closing_displacement_m``, ``contact_area_m2``,
        ``contact_area_faces_m2``, ``patch_centre_<finger>_<axis>_m``) and ``mesh_size_m``
        (:mod:`softgrasp.experiments.patch`), the
        per-step curves (:func:`curve_columns`)
        (``curve_*``), the ground truth (``linear_instability_m_s2``,
        ``failure_accel_00_m_s2``..``15``, ``pickup_success``; NaN without a shake) and wall
        times (``squeeze_wall_time_s`` up to the last squeeze step, ``metrics_wall_time_s``,
        ``shake_wall_time_s``: pickup + shake) and CPU times of this process
        (``simulate_cpu_time_s``: squeeze and shake; ``metrics_cpu_time_s``;
        ``shake_cpu_time_s``), steadier than wall times on a shared machine.

    Raises:
        SoftGraspError: an invalid grasp or a diverged solver (recorded by the runner).
    """
    from softgrasp.metrics.frame import trajectory_metrics
    from softgrasp.sim.protocols import defgraspsim_target_force
    from softgrasp.sim.scene import Grasp

    simulate = default_simulate if simulate is None else simulate
    p = task.payload
    mesh = load_mesh(p.source, p.resolution)
    material = Material(**dataclasses.asdict(p.material))
    grasp = Grasp.from_pose(p.pose, grasp_id=p.grasp_index)
    metric_options = dataclasses.asdict(p.metrics)
    budget = p.metrics.budget
    friction = p.metrics.friction
    settings = evaluation_settings(p.metrics)
    levels = list(p.squeeze.force_levels) or None
    target = p.squeeze.target_force
    if target is None:
        target = max(levels) if levels else defgraspsim_target_force(mesh, material, friction)
    marks: list[float] = []
    start, cpu_start = time.perf_counter(), time.process_time()
    trajectory, truth = simulate(
        mesh, material, grasp, target_force=None if levels else target,
        steps=p.squeeze.steps, levels=levels, settings=settings, shake=p.shake.enabled,
        max_acceleration=p.shake.max_acceleration, resolution=p.shake.resolution,
        relative_resolution=p.shake.relative_resolution, criterion=str(p.shake.criterion),
        time_step=p.shake.time_step, ladder=tuple(p.shake.levels),
        callback=lambda *_: marks.append(time.perf_counter()),
        settle_cache=p.settle_cache or None)
    end = time.perf_counter()
    simulate_cpu = time.process_time() - cpu_start
    # ShakeResult.cpu_time_s is the CPU time of pickup + shake; the wall split comes from the
    # time of the last squeeze step (callback)
    shake_cpu = float(truth.cpu_time_s) if truth is not None else math.nan
    squeeze_end = marks[-1] if marks else end - (0.0 if truth is None else shake_cpu)
    metrics_start, metrics_cpu_start = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:  # recorded in the row, not printed
        warnings.simplefilter("always", ContactDataWarning)
        series = trajectory_metrics(trajectory, **metric_options)
    for item in caught:
        if not issubclass(item.category, ContactDataWarning):
            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    contact_warnings = [str(w.message) for w in caught
                        if issubclass(w.category, ContactDataWarning)]
    metrics_time = time.perf_counter() - metrics_start
    metrics_cpu = time.process_time() - metrics_cpu_start

    applied = np.asarray(trajectory.scalars.get("applied_force_n", 2 * trajectory.grip_force),
                         dtype=float)
    frame_index = _target_frame(applied, float(target))
    mass = float(trajectory.frames[0].object_mass)
    row: dict[str, Any] = {
        "object": p.object, "grasp_index": p.grasp_index, "resolution": p.resolution,
        "source": p.source, "sampler_seed": p.sampler_seed, "pose": list(p.pose),
        "vertex_count": mesh.vertex_count, "tet_count": mesh.tet_count,
        "object_mass_kg": mass, "weight_n": mass * GRAVITY,
        "target_force_n": float(target), "target_frame": -1 if frame_index is None else frame_index,
        "budget": budget, "friction": friction,
        "youngs_modulus_pa": material.youngs_modulus, "softgrasp_version": __version__,
        "git_revision": source_revision() or "",
    }
    columns = metric_columns(budget)
    if frame_index is None:  # the target force was never reached: metrics are NaN
        logger.warning("%s: the squeeze never reached %.3f N", task.task_id, target)
        row.update({name: math.nan for name in columns})
        row.update({"reached_force_n": math.nan, "grip_force_n": math.nan})
        row.update({f"radial_load_{j:02d}_n": math.nan for j in range(DIRECTION_COUNT)})
    else:
        at = series[frame_index]
        values = at.as_dict()
        row.update({column: _float(values[name]) for column, name in columns.items()})
        row["reached_force_n"] = float(applied[frame_index])
        row["grip_force_n"] = float(at.grip_force)
        row.update({f"radial_load_{j:02d}_n": float(v) for j, v in enumerate(at.radial_loads)})
    from softgrasp.metrics.damage import DamageMeasures, trajectory_damage

    row.update((DamageMeasures.missing() if frame_index is None else trajectory_damage(
        trajectory, mesh.rest_positions, mesh.tets, frame_index, mesh.rest_volumes)).as_columns())
    row.update(_squeeze_state(trajectory, mesh, frame_index))
    weight = row["weight_n"]
    for tag in dict.fromkeys((budget.lower(), "b1", "b3")):
        row[f"q_sec_{tag}_over_weight"] = row[f"q_sec_{tag}_n"] / weight
    row["curve_force_n"] = applied.tolist()
    row["curve_grip_force_n"] = [float(v) for v in trajectory.grip_force]
    for column, name in curve_columns(budget).items():
        row[column] = [_float(v) for v in series.column(name)]
    accelerations = (np.full(DIRECTION_COUNT, math.nan) if truth is None
                     else np.asarray(truth.failure_accelerations, dtype=float))
    row["linear_instability_m_s2"] = math.nan if truth is None else float(truth.mean)
    row["min_failure_accel_m_s2"] = math.nan if truth is None else float(truth.minimum)
    row["pickup_success"] = None if truth is None else bool(truth.pickup_success)
    row["shake_statuses"] = "" if truth is None else ";".join(truth.statuses)
    censored = 0 if truth is None else sum(is_censored(s) for s in truth.statuses)
    row["shake_criterion"] = "" if truth is None else str(p.shake.criterion)
    row["shake_censored_count"] = censored
    row["ground_truth_censored"] = None if truth is None else censored > 0
    pickup = getattr(truth, "pickup", None)
    row["pickup_reason"] = str(getattr(pickup, "reason", ""))
    row.update({f"failure_accel_{j:02d}_m_s2": float(a) for j, a in enumerate(accelerations)})
    scalars = trajectory.scalars
    row["newton_iterations_total"] = (int(np.sum(scalars["newton_iterations"]))
                                      if "newton_iterations" in scalars else -1)
    row["squeeze_wall_time_s"] = squeeze_end - start
    row["metrics_wall_time_s"] = metrics_time
    row["shake_wall_time_s"] = end - squeeze_end if truth is not None else math.nan
    row["shake_cpu_time_s"] = shake_cpu
    row["metric_wall_time_s"] = row["squeeze_wall_time_s"] + metrics_time  # Table II "metric"
    row["simulate_cpu_time_s"] = simulate_cpu  # this process's CPU: squeeze (+ shake)
    row["metrics_cpu_time_s"] = metrics_cpu
    row["contact_warning_count"] = len(contact_warnings)
    row["contact_warning_first"] = contact_warnings[0] if contact_warnings else ""
    row["trajectory"] = ""
    if p.trajectory_path:
        path = Path(p.trajectory_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        trajectory.save(path)
        row["trajectory"] = str(Path("trajectories") / path.name)
    return row


def _squeeze_state(trajectory: Any, mesh: TetMesh, frame_index: int | None) -> dict[str, Any]:
    """The squeeze at the target frame beyond the metrics: ``closing_displacement_m`` (per
    finger, from first contact), the contact patch (:mod:`softgrasp.experiments.patch`:
    ``contact_area_m2``, ``contact_area_faces_m2``, ``patch_centre_<finger>_<axis>_m``) and the
    mesh size ``mesh_size_m``; NaN where the target was not reached or the trajectory lacks the
    data."""
    from softgrasp.experiments.patch import (
        PatchMeasures,
        mesh_size,
        patch_centres,
        patch_measures,
    )

    columns: dict[str, Any] = {"mesh_size_m": mesh_size(mesh), "closing_displacement_m": math.nan}
    patch = PatchMeasures.missing()
    if frame_index is not None:
        frame = trajectory.frames[frame_index]
        closing = trajectory.scalars.get("closing_displacement_m")
        if closing is not None:
            columns["closing_displacement_m"] = float(closing[frame_index])
        positions = trajectory.fields.get("positions")
        if positions is not None and np.shape(positions)[1:] == mesh.rest_positions.shape:
            patch = patch_measures(mesh, positions[frame_index], frame)
        else:
            patch = PatchMeasures(math.nan, math.nan, patch_centres(frame))
    columns.update(patch.as_columns())
    return columns


def object_sources(config: ExperimentConfig) -> list[tuple[str, str]]:
    """(source, table name) of each object of the experiment: the mesh file, or built-ins."""
    if config.mesh:
        return [(config.mesh, Path(config.mesh).stem)]
    from softgrasp.objects import list_objects

    names = config.objects or list_objects()
    unknown = sorted(set(names) - set(list_objects()))
    if unknown:
        raise InvalidConfigError(f"unknown object(s) {unknown}; built-in: {list_objects()}")
    return [(name, name) for name in names]


DEFGRASPSIM_SAMPLING = {"order": "rolls_first", "min_width": 0.002}
"""Sampler options of the paper experiments: DefGraspSim's candidate order (every roll of a pair
first) and the 2 mm minimum width they were run with, so their candidates stay as published."""


def candidate_tasks(config: ExperimentConfig, run_dir: str | os.PathLike | None, *,
                    resolution: str | None = None, count: int | None = None,
                    id_suffix: str = "", sampling: dict[str, Any] | None = None,
                    on_rest_state: bool = False) -> list[Task[GraspPayload]]:
    """Sample ``count`` antipodal candidates per object and make one task per grasp.

    With ``on_rest_state`` the candidates are sampled on the object as it rests on the platform
    (:func:`settled_object`, stored in the run's settle folder for the grasps to reuse), not on
    the mesh as read: an object that tips or rolls when it settles would otherwise carry
    candidates that no longer touch it, or that start inside it.

    ``sampling`` holds options of :func:`~softgrasp.sampling.sample_antipodal_grasps`
    (:data:`DEFGRASPSIM_SAMPLING` when None). The sampler seed of object i is
    :func:`object_seed` (config.seed, i), so adding objects or candidates never changes earlier
    ones; it is recorded in every row. Task ids are
    ``<object><id_suffix>-g<index:03d>``. The tasks interleave the objects (grasp 0 of every
    object, then grasp 1, ...), so a run that is stopped early still covers every object.
    """
    from softgrasp.sampling import sample_antipodal_grasps

    resolution = resolution or config.resolution
    count = count or config.grasps_per_object
    per_object: list[list[Task[GraspPayload]]] = []
    for object_index, (source, name) in enumerate(object_sources(config)):
        tasks: list[Task[GraspPayload]] = []
        per_object.append(tasks)
        mesh = load_mesh(source, resolution)
        seed = object_seed(config.seed, object_index)
        sampled_on = _rest_shape(mesh, config, run_dir, name) if on_rest_state else mesh
        candidates = sample_antipodal_grasps(
            sampled_on, count=count, friction=config.metrics.friction, rng=seed,
            **(DEFGRASPSIM_SAMPLING if sampling is None else sampling))
        if len(candidates.poses) < count:
            logger.warning("%s: only %d of %d grasp candidates found", name,
                           len(candidates.poses), count)
        for index, pose in enumerate(candidates.poses):
            task_id = f"{name}{id_suffix}-g{index:03d}"
            tasks.append(Task(task_id, grasp_payload(
                config, source=source, resolution=resolution, grasp_index=index, pose=pose,
                sampler_seed=seed, run_dir=run_dir, task_id=task_id, object_name=name)))
    rounds = itertools.zip_longest(*per_object)
    return [task for round_ in rounds for task in round_ if task is not None]
