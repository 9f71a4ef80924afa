"""evaluate_grasp with a fake simulation: row columns, units, the target frame, ground truth."""

import dataclasses
import math

import numpy as np
import pytest
from _fakes import fake_evaluate_grasp, fake_simulate

from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError
from softgrasp.experiments.config import (
    ExperimentConfig,
    MetricsConfig,
    ShakeConfig,
    SqueezeConfig,
)
from softgrasp.experiments.evaluate import (
    candidate_tasks,
    default_simulate,
    evaluate_grasp,
    object_seed,
)
from softgrasp.experiments.runner import Task


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    config = ExperimentConfig(objects=("box",), grasps_per_object=2,
                              squeeze=SqueezeConfig(target_force=6.0, steps=5))
    return run_dir, candidate_tasks(config, run_dir)


def test_row_has_unit_columns_metrics_at_the_target_and_ground_truth(tasks):
    run_dir, (task, _) = tasks
    row = evaluate_grasp(task, simulate=fake_simulate)
    # the fake's total squeeze force is 2, 4, ..., 20 N: 6 N is reached at frame 2
    assert row["target_frame"] == 2 and row["reached_force_n"] == pytest.approx(6.0)
    for column in ("q_sec_bf_n", "q_dir_bf_n", "epsilon_bf_n", "volume_bf_n6",
                   "q_sec_bf_uncapped_n", "q_sec_b1_n", "q_dir_b1_n", "epsilon_b1_n",
                   "volume_b1_n6", "q_sec_b3_n", "q_sec_bf_over_weight", "q_sec_b1_over_weight",
                   "linear_instability_m_s2", "vertex_count", "squeeze_wall_time_s",
                   "shake_wall_time_s", "sampler_seed", "radial_load_15_n",
                   "failure_accel_00_m_s2", "failure_accel_15_m_s2"):
        assert column in row, column
    assert row["linear_instability_m_s2"] == pytest.approx(np.linspace(5, 50, 16).mean())
    assert row["shake_cpu_time_s"] == 0.25 and row["pickup_success"] is True
    assert row["squeeze_wall_time_s"] > 0 and row["shake_wall_time_s"] >= 0
    assert row["budget"] == "BF"
    assert math.isfinite(row["q_sec_b3_n"]) and row["q_sec_b3_n"] >= row["q_sec_b1_n"] > 0
    for column in ("q_sec_bf_n", "q_sec_b1_n", "epsilon_bf_n", "q_sec_bf_uncapped_n"):
        assert len(row[f"curve_{column}"]) == 10 and row[f"curve_{column}"][2] == row[column]
    assert not any(name in row for name in ("q_sec_n", "epsilon_n", "curve_q_sec_n"))
    assert row["vertex_count"] == 403 or row["vertex_count"] > 300
    saved = Trajectory.load(run_dir / row["trajectory"])
    assert len(saved) == 10
    assert row["sampler_seed"] == object_seed(0, 0)
    # The revision that computed the row ("" outside a git checkout).
    from softgrasp.experiments.provenance import git_revision

    assert row["git_revision"] == (git_revision() or "")


def test_target_never_reached_gives_nan_metrics_not_an_error(tmp_path):
    config = ExperimentConfig(objects=("box",), grasps_per_object=1,
                              squeeze=SqueezeConfig(target_force=100.0),
                              shake=ShakeConfig(enabled=False), save_trajectories=False,
                              metrics=MetricsConfig(include_b3=False))
    (task,) = candidate_tasks(config, tmp_path)
    row = evaluate_grasp(task, simulate=fake_simulate)
    assert row["target_frame"] == -1 and math.isnan(row["q_sec_bf_n"])
    assert math.isnan(row["q_sec_b1_n"])
    assert math.isnan(row["linear_instability_m_s2"]) and row["trajectory"] == ""


def test_sampling_is_reproducible_and_one_stream_per_object(tmp_path):
    config = ExperimentConfig(objects=("box", "capsule"), grasps_per_object=3)
    first = candidate_tasks(config, tmp_path)
    again = candidate_tasks(config.with_overrides(objects=("box",)), tmp_path)
    box = [t for t in first if t.payload.object == "box"]
    assert [t.payload.pose for t in box] == [t.payload.pose for t in again]
    assert len({t.task_id for t in first}) == 6
    # Interleaved: a run stopped early still has grasps of every object.
    assert [t.task_id for t in first[:2]] == ["box-g000", "capsule-g000"]


def test_fake_evaluate_grasp_is_picklable():
    import pickle

    assert pickle.loads(pickle.dumps(fake_evaluate_grasp)) is fake_evaluate_grasp


def test_shake_with_force_levels_is_a_config_error(tmp_path):
    with pytest.raises(InvalidConfigError, match="force_levels"):
        default_simulate(None, None, None, target_force=None, steps=2, levels=[1.0, 2.0],
                         shake=True)
    assert isinstance(Task("x", {}), Task)


def test_smallest_force_reaching_a_quality_on_a_trajectory():
    from _fakes import example_trajectory

    from softgrasp.experiments.plan import smallest_force_reaching
    from softgrasp.metrics import trajectory_metrics

    full = example_trajectory()
    trajectory = dataclasses.replace(full, frames=full.frames[:6],
                                     scalars={k: v[:6] for k, v in full.scalars.items()})
    q = trajectory_metrics(trajectory).column("q_sec")
    wanted = 0.5 * (q[3] + q[4]) if q[4] > q[3] else q[4]
    total, grip, index = smallest_force_reaching(trajectory, wanted)
    assert index == int(np.flatnonzero(q >= wanted)[0])
    assert grip == pytest.approx(trajectory.grip_force[index]) and total == pytest.approx(2 * grip)
    assert smallest_force_reaching(trajectory, 1e9)[2] is None


def test_a_ground_truth_held_at_the_cap_is_censored_in_new_and_old_rows():
    from softgrasp.experiments.monotonicity import ground_truth_censored
    from softgrasp.ground_truth import is_censored

    assert ground_truth_censored({"ground_truth_censored": True, "shake_statuses": ""})
    assert not ground_truth_censored({"ground_truth_censored": "False",
                                      "shake_statuses": "censored"})  # the column wins
    # results.csv files written before the column: the statuses, "held" meaning censored
    assert ground_truth_censored({"shake_statuses": "failed;held;failed"})
    assert not ground_truth_censored({"shake_statuses": "failed;no_grasp"})
    assert is_censored("held") and is_censored("censored") and not is_censored("wobbly")
