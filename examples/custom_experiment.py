"""Your own experiment configuration: a small quality-vs-force sweep, written as TOML and run.

    python examples/custom_experiment.py [--out-dir DIR]

The same file runs from the command line as ``softgrasp run my_sweep.toml --out-dir DIR``; the
shipped configurations (``softgrasp run force_sweep``, ``monotonicity``, ``timing``, ...) live in
``src/softgrasp/configs/`` and make good starting points. Every key is checked: an unknown one is
an error, so a typo cannot silently fall back to a default.

Here: the built-in box and short cylinder, two antipodal grasps each, squeezed through four total
squeeze forces (one load step each), every metric at every level, no shake. The run directory
gets config.toml, config.json, environment.json, results.csv (one row per grasp), the
trajectories and analysis.json. The script checks its result: every grasp finished, and at each
level the contact forces the simulator measured carry the commanded squeeze: the mean finger
normal force is half the total within 10 % (contact normals tilted off the closing axis and the
platform's friction make up the difference: up to 5 % at 1 N here, about 1 % from 2 N on).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from softgrasp.experiments.results import read_results
from softgrasp.experiments.run import resolve_config, run_experiment

MY_SWEEP = """\
name = "force_sweep"
objects = ["box", "short_cylinder"]
resolution = "coarse"
grasps_per_object = 2
seed = 3
workers = 1

[material]
youngs_modulus = 5e5         # a stiffer foam than the default 2e5 Pa
poisson_ratio = 0.35
density = 600.0

[squeeze]
force_levels = [1.0, 2.0, 4.0, 8.0]   # total squeeze force, both fingers [N]

[metrics]
friction = 0.6
include_b3 = true

[shake]
enabled = false
"""

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out-dir", type=Path, default=None,
                    help="run directory (default: a temporary one, removed afterwards)")
out_dir = parser.parse_args().out_dir

with tempfile.TemporaryDirectory() as scratch:
    config_file = Path(scratch) / "my_sweep.toml"
    config_file.write_text(MY_SWEEP)
    config, text = resolve_config(config_file)          # what `softgrasp run FILE` does
    run_dir = out_dir or Path(scratch) / "run"
    result = run_experiment(config, run_dir, config_text=text, progress=False)
    rows = read_results(run_dir)
    levels = np.array(config.squeeze.force_levels)
    for row in rows:
        grip = np.array(row["curve_grip_force_n"])
        q_sec = np.array(row["curve_q_sec_b3_n"])
        print(f"{row['task_id']:>22}: {row['status']}, mean finger force "
              f"{np.round(grip, 3).tolist()} N, Q_sec (B3) {np.round(q_sec, 3).tolist()} N")
    print(f"{len(rows)} grasps in {result.wall_time_s:.1f} s; tables in "
          f"{run_dir / 'analysis.json'}")
    assert len(rows) == 4 and all(row["status"] == "ok" for row in rows)
    assert {row["object"] for row in rows} == {"box", "short_cylinder"}
    for row in rows:
        np.testing.assert_allclose(row["curve_grip_force_n"], levels / 2, rtol=0.10)
    assert (run_dir / "analysis.json").is_file() and (run_dir / "config.toml").read_text() == text
print("custom_experiment: ok")
