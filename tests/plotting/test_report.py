"""Figures are written as PNG + SVG; the HTML report is self-contained and embeds them."""

import re

import numpy as np

from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.plotting.figures import (
    min_max,
    plot_metric_vs_ground_truth,
    plot_quality_vs_force,
    plot_timing,
)
from softgrasp.plotting.report import Scene3D, Section, render_report, write_report


def test_min_max_normalisation():
    np.testing.assert_allclose(min_max([2.0, 4.0, 3.0]), [0.0, 1.0, 0.5])
    np.testing.assert_array_equal(min_max([5.0, 5.0]), [0.0, 0.0])


def test_figures_and_report(tmp_path):
    rng = np.random.default_rng(0)
    gt = rng.uniform(0, 50, 12)
    paths = plot_metric_vs_ground_truth(gt, {"q_sec": gt + rng.normal(0, 2, 12),
                                             "volume": rng.uniform(0, 1, 12)},
                                        tmp_path / "fig4", title="box",
                                        monotonicity={"q_sec": 0.8})
    assert [p.suffix for p in paths] == [".png", ".svg"] and all(p.stat().st_size for p in paths)
    forces = np.arange(1, 21.0)
    plot_quality_vs_force(forces, {"grasp 1": np.minimum(forces, 8)}, tmp_path / "fig5",
                          plateau_onsets={"grasp 1": 8.0})
    plot_timing([400, 1500], {"metric": [1.0, 4.0]}, tmp_path / "timing",
                reference={"paper metric": ([364, 1198], [5, 7.9])})
    mesh = box_tet_mesh([0.02, 0.02, 0.04], [2, 2, 3])
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1)
    remap[ids] = np.arange(len(ids))
    scene = Scene3D(positions=mesh.rest_positions[ids], faces=remap[mesh.surface_faces],
                    displacement=np.linalg.norm(mesh.rest_positions[ids], axis=1),
                    contacts=[[0.01, 0, 0]], contact_fingers=[1], caption="box")
    out = write_report(tmp_path / "report.html", "Test report", [
        Section("Monotonicity", paragraphs=["text"], tables=[("table", [{"a": 1.5, "b": "x"}])],
                figures=[("figure 4", paths[1])], scene=scene)])
    page = out.read_text()
    assert "<svg" in page and "softgraspViewer(document.getElementById('viewer0')" in page
    assert "<td>1.5</td>" in page
    # offline: no external scripts, styles or images
    assert not re.search(r"""(src|href)=["']https?://""", page)
    assert render_report("t", []).startswith("<!DOCTYPE html>")
