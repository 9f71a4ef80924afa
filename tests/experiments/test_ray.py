"""The --ray path: the same tasks through ray.remote on a local Ray instance."""

import pytest
from _fakes import fake_evaluate

from softgrasp.experiments.config import ExperimentConfig, SqueezeConfig
from softgrasp.experiments.run import run_experiment

ray = pytest.importorskip("ray", reason="ray is not installed (pip install softgrasp[ray])")


@pytest.mark.slow
def test_ray_runs_the_same_tasks_and_resumes_locally(tmp_path):
    config = ExperimentConfig(objects=("box",), grasps_per_object=3, workers=1,
                              squeeze=SqueezeConfig(steps=3))
    result = run_experiment(config, tmp_path / "run", ray_address="local",
                            evaluate=fake_evaluate, progress=False)
    assert not ray.is_initialized()  # the instance it started is shut down
    assert [r["status"] for r in result.rows] == ["ok", "diverged", "ok"]
    again = run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert again.tasks_run == 0 and len(again.rows) == 3
