"""Every kind of report opened offline in headless Chromium: no console error, the 3D canvases
paint, a screenshot kept as a test artefact.

Chromium comes from the distribution (``.ci/run`` installs Debian's ``chromium`` when it is
missing). Where no Chromium can be found the test is skipped with that reason (shown by ``-ra``).
Screenshots go to ``$SOFTGRASP_ARTIFACTS/browser`` (default ``test-artifacts/browser`` in the
repository, ignored by git).
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

from _fakes import fake_evaluate  # noqa: E402
from _report_fakes import fake_pickup, stretched_evaluate  # noqa: E402

from softgrasp.experiments import plan as plan_module  # noqa: E402
from softgrasp.experiments.config import (  # noqa: E402
    ExperimentConfig,
    PlanningConfig,
    SqueezeConfig,
    TimingConfig,
)
from softgrasp.experiments.plan import plan_config  # noqa: E402
from softgrasp.experiments.run import run_experiment  # noqa: E402

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--enable-logging=stderr",
         "--virtual-time-budget=5000", "--window-size=1200,3000")
ARTIFACTS = Path(os.environ.get("SOFTGRASP_ARTIFACTS",
                                Path(__file__).resolve().parents[2] / "test-artifacts"))


def browser() -> str:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no headless Chromium on PATH (.ci/run installs Debian's chromium with "
                "`apt-get install -y chromium`; it could not be installed here)")


def objects(name, **changes):
    base = ExperimentConfig(name=name, objects=("box", "tall_cylinder"), grasps_per_object=4,
                            workers=1, squeeze=SqueezeConfig(steps=3))
    return base.with_overrides(**changes)


def make_runs(root: Path, monkeypatch) -> dict[str, Path]:
    """One small run of every kind, with fake evaluations (no simulator)."""
    from softgrasp.cli._report import write_run_report

    monkeypatch.setattr(plan_module, "evaluate_pickup", fake_pickup)
    runs = {
        "plan": (plan_config("box", candidates=5, top=3, quality=0.01, workers=1, steps=3,
                             max_deformation=4.5e-4), stretched_evaluate),
        "monotonicity": (objects("monotonicity"), stretched_evaluate),
        "force_sweep": (objects("force_sweep", squeeze=SqueezeConfig(
            force_levels=(1.0, 2.0, 3.0, 4.0))), fake_evaluate),
        "timing": (objects("timing", timing=TimingConfig(resolutions=("coarse",),
                                                         grasps_per_resolution=2)),
                   fake_evaluate),
        "planning": (objects("planning", planning=PlanningConfig(top=2)), fake_evaluate),
    }
    out = {}
    for kind, (config, evaluate) in runs.items():
        run_experiment(config, root / kind, evaluate=evaluate, progress=False)
        out[kind] = write_run_report(root / kind)
    return out


def open_offline(executable: str, page: Path, profile: Path, screenshot: Path
                 ) -> tuple[str, str]:
    """(DOM after load, browser log) of ``page`` opened from disk, with a screenshot."""
    done = subprocess.run(
        [executable, *FLAGS, f"--user-data-dir={profile}", f"--screenshot={screenshot}",
         "--dump-dom", page.resolve().as_uri()],
        capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout, done.stderr


def test_every_kind_of_report_renders_offline_without_errors(tmp_path, monkeypatch):
    executable = browser()
    reports = make_runs(tmp_path / "runs", monkeypatch)
    folder = ARTIFACTS / "browser"
    folder.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    for kind, page in reports.items():
        html = page.read_text()
        assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html), kind
        screenshot = folder / f"{kind}.png"
        screenshot.unlink(missing_ok=True)
        dom, log = open_offline(executable, page, tmp_path / f"profile-{kind}", screenshot)
        console = [line for line in log.splitlines() if ":CONSOLE" in line]
        assert not console, f"{kind}: console output\n" + "\n".join(console)
        assert 'data-errors="0"' in dom, f"{kind}: {re.findall(r'data-errors=.[0-9]+.', dom)}"
        painted = [int(n) for n in re.findall(r'data-painted="(\d+)"', dom)]
        canvases = dom.count("<canvas")
        assert canvases >= 1 and len(painted) == canvases, (kind, canvases, painted)
        assert min(painted) > 200, (kind, painted)  # each view drew its surface
        with Image.open(screenshot) as image:
            pixels = image.convert("L").point(lambda v: 255 if v < 245 else 0).getbbox()
            assert pixels is not None, f"{kind}: blank screenshot"
            histogram = image.convert("L").histogram()
            assert sum(histogram[:245]) > 20_000, f"{kind}: screenshot nearly blank"


def test_a_contact_behind_the_object_is_hidden(tmp_path):
    """Depth-correct points: of two contacts at the centres of opposite faces of a box, the one
    on the face turned away from the default camera (which looks from -x, -y, +z) is hidden."""
    import numpy as np

    from softgrasp.experiments.report import SceneContent, SurfaceState
    from softgrasp.geometry.primitives import box_tet_mesh
    from softgrasp.plotting.report import Section, write_report

    executable = browser()
    mesh = box_tet_mesh([0.04, 0.04, 0.04], [2, 2, 2])
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1)
    remap[ids] = np.arange(len(ids))
    state = SurfaceState(positions=mesh.rest_positions[ids],
                         points=[[-0.02, 0, 0], [0.02, 0, 0]], point_groups=[0, 1])
    scene = SceneContent(faces=remap[mesh.surface_faces], states=[state])
    page = write_report(tmp_path / "depth.html", "depth", [Section("box", scene=scene)])
    dom, _ = open_offline(executable, page, tmp_path / "profile", tmp_path / "depth.png")
    assert 'data-errors="0"' in dom and 'data-points="1/2"' in dom
