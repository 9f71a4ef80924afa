"""Figures are written as PNG + SVG; the HTML report is self-contained, answer first, labelled,
strict in its embedded data, and its grippers sit where the object is."""

import json
import math
import re

import numpy as np
import pytest

from softgrasp.experiments.columns import (
    COLUMNS,
    column,
    format_value,
    glossary,
    strict,
    text_table,
)
from softgrasp.experiments.report import (
    FIELDS,
    GraspGlyph,
    SceneContent,
    SurfaceState,
    gripper_glyph,
)
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.plotting.figures import (
    min_max,
    plot_metric_vs_ground_truth,
    plot_quality_vs_force,
    plot_success_rates,
    plot_timing,
)
from softgrasp.plotting.report import Section, render_report, scene_json, write_report


def test_min_max_normalisation():
    np.testing.assert_allclose(min_max([2.0, 4.0, 3.0]), [0.0, 1.0, 0.5])
    np.testing.assert_array_equal(min_max([5.0, 5.0]), [0.0, 0.0])


def box_scene():
    mesh = box_tet_mesh([0.04, 0.02, 0.06], [2, 2, 3])
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1)
    remap[ids] = np.arange(len(ids))
    rest = SurfaceState(positions=mesh.rest_positions[ids])
    squeezed = SurfaceState(positions=mesh.rest_positions[ids] * [0.98, 1, 1],
                            fields={"deformation": np.abs(mesh.rest_positions[ids, 0]) * 0.02,
                                    "stress": np.full(len(ids), np.nan)},
                            points=[[0.0196, 0, 0], [-0.0196, 0, 0]], point_groups=[0, 1])
    # approach along -z (from above), closing along the object's x axis
    pose = [0, 0, 0.13, 0, 0, 1, 0]
    glyph = gripper_glyph(pose, mesh.rest_positions, label="#1 box-g000", value=0.5, state=1,
                          text="held")
    return mesh, SceneContent(faces=remap[mesh.surface_faces], states=[rest, squeezed],
                              fields=FIELDS, glyphs=[glyph], glyph_legend=column("q_sec_n"),
                              selected=0, caption="box")


def test_gripper_pads_touch_the_object_where_it_is_between_them():
    mesh, scene = box_scene()
    (glyph,) = scene.glyphs
    xs = glyph.pads[:, :, 0]
    # the box is 40 mm wide along the closing axis: the inner pad faces sit at x = -/+ 20 mm
    inner = sorted(pad[np.argmin(np.abs(pad))] for pad in xs)  # the face nearer the centre
    assert inner == pytest.approx([-0.02, 0.02], abs=1e-12)
    assert xs.max() - xs.min() == pytest.approx(0.04 + 2 * 0.0102)  # plus two pad thicknesses
    np.testing.assert_allclose(glyph.center, [0, 0, 0.13 - 0.10], atol=1e-12)  # standoff
    # nothing between the pads: the full opening
    far = gripper_glyph([0, 0.5, 0.13, 0, 0, 1, 0], mesh.rest_positions, label="x", value=1)
    gap = sorted(abs(pad[np.argmin(np.abs(pad))]) for pad in far.pads[:, :, 0])
    assert gap == pytest.approx([0.04, 0.04])


def test_figures_and_report(tmp_path):
    rng = np.random.default_rng(0)
    gt = rng.uniform(0, 50, 12)
    paths = plot_metric_vs_ground_truth(gt, {"q_sec": gt + rng.normal(0, 2, 12),
                                             "volume": rng.uniform(0, 1, 12)},
                                        tmp_path / "fig4", title="box",
                                        monotonicity={"q_sec": 0.8, "volume": None})
    assert [p.suffix for p in paths] == [".png", ".svg"] and all(p.stat().st_size for p in paths)
    forces = np.arange(1, 21.0)
    plot_quality_vs_force(forces, {"grasp 1": np.minimum(forces, 8), "grasp 2": forces},
                          tmp_path / "fig5", plateau_onsets={"grasp 1": 8.0, "grasp 2": None})
    plot_timing([400, 1500], {"metric": [1.0, 4.0]}, tmp_path / "timing",
                reference={"paper metric": ([364, 1198], [5, 7.9])})
    bars = plot_success_rates(["pickup", "shake 5 m/s^2"], {"Q": [0.8, 0.6], "random": [0.7, None]},
                              tmp_path / "bars", lows={"Q": [0.7, 0.5], "random": [0.6, None]},
                              highs={"Q": [0.9, 0.7], "random": [0.8, None]})
    assert bars[1].read_text().startswith("<?xml")
    _, scene = box_scene()
    out = write_report(tmp_path / "report.html", "Test report", [
        Section("Answer", paragraphs=["the best grasp"], items=["#1 held"], scene=scene),
        Section("Tables", tables=[("ranked", [{"rank": 1, "task_id": "box-g000",
                                               "q_sec_n": 0.0959, "peak_von_mises_pa": 1832.9,
                                               "plateau_onset_n": math.nan, "q_dir_n": None},
                                              {"task_id": "box-g001", "status": "diverged",
                                               "message": "no equilibrium " * 20,
                                               "plateau_onset_n": 3.0}])],
                figures=[("figure 4", paths[1])]),
        Section("Configuration", tables=[("config", [{"parameter": "seed", "value": 0}])],
                folded=True)])
    page = out.read_text()
    assert "<svg" in page and "softgraspViewer(document.getElementById('view0')" in page
    assert page.index("Answer") < page.index("Tables") < page.index("Configuration")
    # columns by label and unit, the machine name as a tooltip; NaN shown as '-'
    assert "<th title='q_sec_n'>gravity resistance Q_sec, B1 [N]</th>" in page
    assert "<th title='peak_von_mises_pa'>peak stress (von Mises) [kPa]</th>" in page
    assert "<td>1.83</td>" in page and "<td>-</td>" in page
    assert "title='q_dir_n'" not in page  # a column without any value is left out
    assert "<tr class='failed'>" in page and "class='msg'" in page
    assert "<details><summary><h2>Configuration</h2></summary>" in page
    assert "<div class='scroll'><table>" in page
    # offline: no external scripts, styles or images; an error hook before the viewer
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", page)
    assert page.index("data-errors") < page.index("function softgraspViewer")
    assert render_report("t", []).startswith("<!DOCTYPE html>")


def strict_loads(text):
    def refuse(constant):
        raise AssertionError(f"non-strict JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_scene_data_is_strict_json_and_script_safe():
    _, scene = box_scene()
    data = strict_loads(scene_json(scene))
    assert data["states"][1]["fields"]["stress"][0] is None  # NaN became null
    assert len(data["glyphs"][0]["pads"]) == 2 and len(data["glyphs"][0]["pads"][0]) == 8
    glyph = GraspGlyph(label="</script><b>", value=math.nan, pads=np.zeros((2, 8, 3)),
                       segments=np.zeros((0, 2, 3)), center=np.zeros(3))
    text = scene_json(SceneContent(faces=scene.faces, states=scene.states, glyphs=[glyph]))
    assert "</script>" not in text and strict_loads(text)["glyphs"][0]["value"] is None


def test_columns_table_labels_units_and_strict_values():
    assert column("q_sec_n").heading == "gravity resistance Q_sec, B1 [N]"
    assert column("radial_load_07_n").unit == "N"
    assert column("success_shake_2.5_m_s2").label == "success at shake 2.5 m/s^2"
    unknown = column("new_metric_pa")
    assert unknown.unit == "Pa" and unknown.meaning == "(no description yet)"
    assert format_value("max_deformation_m", 1.67e-4) == "0.167"  # mm
    assert format_value("q_sec_n", None) == format_value("q_sec_n", math.nan) == "-"
    assert format_value("pickup_success", True) == "yes"
    assert strict({"a": [1.0, math.nan, math.inf], "b": {"c": -math.inf}}) == \
        {"a": [1.0, None, None], "b": {"c": None}}
    rows = glossary(["q_sec_n", "radial_load_00_n", "radial_load_01_n", "q_sec_n"])
    assert [r["column"] for r in rows] == ["q_sec_n", "radial_load_00_n"]
    assert all(entry.meaning for entry in COLUMNS.values())


def test_terminal_table_prints_each_quantity_once_with_a_legend():
    lines = text_table([{"rank": 1, "task_id": "box-g038", "q_sec_n": 0.0959,
                         "max_deformation_m": 1.67e-4, "pose": [0.0] * 7},
                        {"rank": 2, "task_id": "box-g010", "q_sec_n": 0.0945,
                         "max_deformation_m": None, "pose": [0.0] * 7}])
    header = lines[0].split()
    assert header == ["rank", "grasp", "Q_sec", "deform"]  # lists (the pose) are left out
    assert lines[1].split() == ["1", "box-g038", "0.0959", "0.167"]
    assert lines[2].split() == ["2", "box-g010", "0.0945", "-"]
    assert lines[-1].strip() == ("legend: Q_sec = gravity resistance Q_sec, B1 [N]; deform = "
                                 "max deformation [mm]")
