"""A corpus of bad inputs for every command and file type, generated in a folder, and a judge.

Each :class:`Case` builds its files under a fresh folder and returns the command line; it is
run in-process through :func:`softgrasp.cli.main` with the simulator replaced by a guard, so a
case that starts simulating bad input is caught in a millisecond instead of running for
minutes. :func:`judge` sorts the outcome into one of

- ``clear``: exit code 2, one line on stderr (``softgrasp CMD: error: ...``), no traceback,
  nothing left under the output names;
- ``unclear``: a non-zero exit, but several lines, no ``error:`` line, or an output left behind;
- ``traceback``: an exception escaped (or a library called ``sys.exit``);
- ``silent``: exit code 0 (the bad input was accepted);
- ``late``: the simulation started on the bad input (an unwritable output noticed after it).

``python tests/cli/_corpus.py`` prints the counts for the softgrasp on ``PYTHONPATH`` (used to
measure the tree before and after a change).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))  # _fakes

POSE = ["0", "0.1", "0", "0.7071068", "0.7071068", "0", "0"]
"""A side grasp of the tiny box and of builtin:cylinder: approach -y, fingers close along x."""

GARBAGE = bytes((i * 97 + 13) % 256 for i in range(2048))
"""Deterministic binary garbage."""

TET_FORMATS = (".msh", ".vtk", ".vtu", ".mesh", ".node", ".tet")
SURFACE_FORMATS = (".obj", ".stl", ".ply", ".off")


class ReachedSimulation(Exception):  # noqa: N818 - a marker, not an error
    """The guard: a case started the simulator."""


class CaseUnavailable(Exception):  # noqa: N818
    """This machine cannot build the case (e.g. no way to make a folder read-only)."""


@dataclass(frozen=True)
class Case:
    """One bad input.

    Attributes:
        name: Unique id.
        command: The sub-command.
        build: Makes the files in a folder, returns argv (without ``softgrasp``).
        match: Regular expression the error line must contain (case-insensitive).
        outputs: Paths relative to the folder that must not exist afterwards.
        simulate: None (the guard raises), or ``"diverge"`` (every squeeze diverges).
    """

    name: str
    command: str
    build: Callable[[Path], list[str]]
    match: str
    outputs: tuple[str, ...] = ()
    simulate: str | None = None


@dataclass
class Outcome:
    code: int | None
    stdout: str
    stderr: str
    error: str = ""          # traceback text of an escaped exception
    reached: bool = False    # the guard fired


CASES: list[Case] = []


def case(name: str, command: str, build: Callable[[Path], list[str]], match: str,
         outputs: tuple[str, ...] = (), simulate: str | None = None) -> None:
    assert all(c.name != name for c in CASES), name
    CASES.append(Case(name, command, build, match, outputs, simulate))


# ------------------------------------------------------------------------------- file makers

def tiny_box():
    from softgrasp.geometry.primitives import box_tet_mesh

    return box_tet_mesh((0.04, 0.03, 0.02), (2, 2, 1))


def write_mesh(tmp: Path, name: str, mesh=None) -> str:
    from softgrasp.io.meshes import write_tet_mesh

    path = tmp / name
    write_tet_mesh(path, tiny_box() if mesh is None else mesh)
    return str(path)


def write_raw_mesh(tmp: Path, name: str, points, tets, triangles=None) -> str:
    """A mesh file with any content (no validation), through meshio or as .tet text."""
    path = tmp / name
    points, tets = np.asarray(points, float), np.asarray(tets, np.int64)
    if path.suffix == ".tet":
        lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in points.tolist()]
        lines += ["t " + " ".join(str(i) for i in t) for t in tets.tolist()]
        path.write_text("\n".join(lines) + "\n")
        return str(path)
    import meshio

    cells = [("tetra", tets)] if len(tets) else []
    if triangles is not None:
        cells.append(("triangle", np.asarray(triangles, np.int64)))
    fmt = {".msh": "gmsh", ".vtu": "vtu", ".vtk": "vtk", ".mesh": "medit"}[path.suffix]
    options = {"binary": False} if fmt == "gmsh" else {}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meshio.write(path, meshio.Mesh(points, cells), file_format=fmt, **options)
    return str(path)


def two_boxes(offset):
    from softgrasp.geometry.mesh import TetMesh

    box = tiny_box()
    return TetMesh(np.vstack([box.rest_positions, box.rest_positions + offset]),
                   np.vstack([box.tets, box.tets + box.vertex_count]))


def write_bytes(tmp: Path, name: str, data: bytes) -> str:
    path = tmp / name
    path.write_bytes(data)
    return str(path)


def cut(path: str, fraction: float = 0.5) -> str:
    data = Path(path).read_bytes()
    Path(path).write_bytes(data[:int(len(data) * fraction)])
    return path


def bad_tet_file(tmp: Path, suffix: str, kind: str) -> str:
    """An empty, truncated or garbage tet-mesh file (a .node/.ele pair: both)."""
    name = f"bad{suffix}"
    if kind == "empty":
        path = write_bytes(tmp, name, b"")
        if suffix == ".node":
            write_bytes(tmp, "bad.ele", b"")
        return path
    if kind == "garbage":
        path = write_bytes(tmp, name, GARBAGE)
        if suffix == ".node":
            write_bytes(tmp, "bad.ele", GARBAGE[::-1])
        return path
    path = write_mesh(tmp, name)
    if suffix == ".node":
        cut(str(tmp / "bad.ele"), 0.5)
        return path
    return cut(path, 0.5 if suffix != ".tet" else 0.02)


def surface(tmp: Path, name: str, scale: float = 1.0, drop: int = 0) -> str:
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.03)
    faces = mesh.faces[drop:]
    path = tmp / name
    trimesh.Trimesh(mesh.vertices * scale, faces, process=False).export(path)
    return str(path)


def flat_surface(tmp: Path, name: str) -> str:
    """A closed surface that encloses no volume (a tetrahedron squashed into a plane)."""
    import trimesh

    vertices = np.array([[0, 0, 0], [0.03, 0, 0], [0, 0.03, 0], [0.01, 0.01, 0]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    path = tmp / name
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    return str(path)


def grasp_h5(tmp: Path, name: str = "grasps.h5", *, poses=None, attrs=None, group=False,
             dataset="poses") -> str:
    import h5py

    path = tmp / name
    with h5py.File(path, "w") as handle:
        if group:
            handle.create_group(dataset).create_dataset("x", data=np.zeros((2, 7)))
        elif poses is not None:
            handle.create_dataset(dataset, data=poses)
        for key, value in (attrs or {}).items():
            handle.attrs[key] = value
    return str(path)


def grasp_json(tmp: Path, document, name: str = "grasps.json") -> str:
    path = tmp / name
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return str(path)


GOOD_POSES = [[0.0, 0.1, 0.0, 0.7071068, 0.7071068, 0.0, 0.0]] * 2


def trajectory_file(tmp: Path, suffix: str = ".npz", change=None, name: str = "traj") -> str:
    """The shipped example trajectory, re-saved, with ``change(flat)`` applied to its arrays."""
    from importlib import resources

    from softgrasp.contacts import Trajectory

    example = Trajectory.load(str(resources.files("softgrasp") / "data" /
                                  "example_trajectory.npz"))
    path = tmp / f"{name}{suffix}"
    example.save(path)
    if change is None:
        return str(path)
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            flat = {k: data[k] for k in data.files}
        change(flat)
        with open(path, "wb") as stream:
            np.savez(stream, **flat)
    else:
        import h5py

        with h5py.File(path, "r") as handle:
            flat = {}
            handle.visititems(lambda n, item: flat.__setitem__(n, item[()])
                              if isinstance(item, h5py.Dataset) else None)
        change(flat)
        with h5py.File(path, "w") as handle:
            for key, value in flat.items():
                value = np.asarray(value)
                handle.create_dataset(key, data=value.astype("S") if value.dtype.kind == "U"
                                      else value)
    return str(path)


def toml(tmp: Path, text: str, name: str = "exp.toml", base: bool = True) -> str:
    """A configuration: a small valid base (one object, one grasp, no shake) plus ``text``."""
    head = ('name = "monotonicity"\nobjects = ["box"]\ngrasps_per_object = 1\nworkers = 1\n'
            if base else "")
    tail = "\n[shake]\nenabled = false\n" if base and "[shake]" not in text else ""
    path = tmp / name
    path.write_text(head + text + tail)
    return str(path)


def unwritable(folder: Path) -> Path:
    """A folder nobody can create files in (chmod for users, the immutable flag for root)."""
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        folder.chmod(0o555)
    else:
        result = subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
        if result.returncode != 0:
            raise CaseUnavailable(f"cannot make {folder} read-only as root (chattr: "
                                  f"{result.stderr.decode(errors='replace').strip()})")
    _LOCKED.append(folder)
    return folder


_LOCKED: list[Path] = []


def restore_writable() -> None:
    while _LOCKED:
        folder = _LOCKED.pop()
        if os.geteuid() != 0:
            folder.chmod(0o755)
        else:
            subprocess.run(["chattr", "-i", str(folder)], capture_output=True)


_TEMPLATE: dict[str, Path] = {}


def run_dir(tmp: Path, name: str = "run") -> Path:
    """A finished small run directory (fake grasp evaluations), copied into ``tmp/name``."""
    if "run" not in _TEMPLATE:
        from _fakes import fake_evaluate

        from softgrasp.experiments.config import ExperimentConfig, ShakeConfig, SqueezeConfig
        from softgrasp.experiments.run import run_experiment

        root = Path(tempfile.mkdtemp(prefix="softgrasp-corpus-"))
        config = ExperimentConfig(name="monotonicity", objects=("box", "tall_cylinder"),
                                  grasps_per_object=3, workers=1,
                                  squeeze=SqueezeConfig(steps=3),
                                  shake=ShakeConfig(enabled=False))
        config = config.with_overrides()
        import dataclasses

        config = dataclasses.replace(
            config, analysis=dataclasses.replace(config.analysis, bootstrap=20))
        run_experiment(config, root / "run", evaluate=fake_evaluate, progress=False)
        _TEMPLATE["run"] = root / "run"
    target = tmp / name
    shutil.copytree(_TEMPLATE["run"], target, ignore=shutil.ignore_patterns(".softgrasp-lock"))
    return target


def first_task(folder: Path) -> Path:
    return sorted((folder / "tasks").glob("[!.]*.json"))[0]


# ------------------------------------------------------------------------------- the cases

def _commands_reading_tet_meshes():
    """(command, argv maker, outputs) for every command that reads a tet-mesh file."""
    def mesh(t, src):
        return ["mesh", src, "-o", str(t / "out.msh")]

    def sample(t, src):
        return ["sample", src, "-o", str(t / "g.h5"), "-n", "2", "--seed", "0"]

    def squeeze(t, src):
        return ["squeeze", src, "--pose", *POSE, "--out", str(t / "t.h5"), "--no-progress"]

    def shake(t, src):
        return ["shake", src, "--pose", *POSE, "--out", str(t / "t.h5"), "--no-progress",
                "--workers", "1"]

    def plan(t, src):
        return ["plan", src, "--out", str(t / "plan"), "--candidates", "2", "--workers", "1",
                "--no-progress"]

    def run(t, src):
        return ["run", _run_with_mesh(t, src), "--out-dir", str(t / "run"), "--no-progress"]

    return {"mesh": (mesh, ("out.msh",)), "sample": (sample, ("g.h5",)),
            "squeeze": (squeeze, ("t.h5",)), "shake": (shake, ("t.h5", "t.shake.json")),
            "plan": (plan, ("plan",)), "run": (run, ("run",))}


def _run_with_mesh(t: Path, src: str) -> str:
    path = t / "exp.toml"
    path.write_text(f'name = "monotonicity"\nmesh = {json.dumps(src)}\ngrasps_per_object = 1\n'
                    f'workers = 1\n[shake]\nenabled = false\n')
    return str(path)


READERS = _commands_reading_tet_meshes()

# Empty, truncated and garbage files of every tet-mesh format.
for _suffix in TET_FORMATS:
    for _kind in ("empty", "truncated", "garbage"):
        for _command in ("mesh", "sample"):
            _make, _outputs = READERS[_command]
            case(f"{_command}-tet{_suffix}-{_kind}", _command,
                 lambda t, s=_suffix, k=_kind, m=_make: m(t, bad_tet_file(t, s, k)),
                 r"bad\.(msh|vtk|vtu|mesh|node|ele|tet)", _outputs)
for _suffix, _command, _kind in ((".msh", "squeeze", "garbage"), (".vtk", "squeeze", "empty"),
                                 (".vtu", "squeeze", "truncated"),
                                 (".mesh", "squeeze", "garbage"),
                                 (".node", "squeeze", "truncated"),
                                 (".tet", "squeeze", "garbage"), (".msh", "shake", "empty"),
                                 (".vtu", "shake", "garbage"), (".msh", "plan", "truncated"),
                                 (".vtk", "plan", "garbage"), (".tet", "plan", "empty"),
                                 (".msh", "run", "garbage"), (".vtu", "run", "truncated")):
    _make, _outputs = READERS[_command]
    case(f"{_command}-tet{_suffix}-{_kind}", _command,
         lambda t, s=_suffix, k=_kind, m=_make: m(t, bad_tet_file(t, s, k)),
         r"bad\.(msh|vtk|vtu|mesh|node|ele|tet)", _outputs)


# Geometry: millimetres, overlapping, disconnected, degenerate, collapsed, NaN, no tets.
def _geometry(kind: str, suffix: str):
    def build(t: Path) -> str:
        box = tiny_box()
        if kind == "millimetres":
            return write_mesh(t, f"geo{suffix}", box.scaled(1000.0))
        if kind == "overlapping":
            return write_mesh(t, f"geo{suffix}", two_boxes([0.01, 0.005, 0.003]))
        if kind == "disconnected":
            return write_mesh(t, f"geo{suffix}", two_boxes([0.1, 0.0, 0.0]))
        points, tets = box.rest_positions.copy(), box.tets.copy()
        if kind == "degenerate":
            points = np.vstack([points, points[:3].mean(axis=0), points[1:4].mean(axis=0)])
            flat = [[0, 1, 2, len(points) - 2]]
            return write_raw_mesh(t, f"geo{suffix}", points, np.vstack([tets, flat]))
        if kind == "collapsed":
            return write_raw_mesh(t, f"geo{suffix}", points,
                                  np.vstack([tets, [[0, 0, 1, 2]]]))
        if kind == "nan":
            points[3] = np.nan
            return write_raw_mesh(t, f"geo{suffix}", points, tets)
        if kind == "triangles-only":
            return write_raw_mesh(t, f"geo{suffix}", points, np.zeros((0, 4)),
                                  triangles=box.surface_faces)
        if kind == "duplicated-tet":
            return write_raw_mesh(t, f"geo{suffix}", points, np.vstack([tets, tets[:1]]))
        raise AssertionError(kind)
    return build


GEOMETRY_MATCH = {"millimetres": r"geo\..*(bounding box|millimetre).*--scale",
                  "overlapping": r"geo\..*overlap", "disconnected": r"geo\..*disconnected",
                  "degenerate": r"geo\..*degenerate", "collapsed": r"geo\..*repeat",
                  "nan": r"geo\..*(nan|inf)", "triangles-only": r"geo\..*no linear tet",
                  "duplicated-tet": r"geo\..*(non-manifold|overlap)"}
for _kind, _commands in (("millimetres", ("mesh", "sample", "squeeze", "shake", "plan", "run")),
                         ("overlapping", ("mesh", "sample", "squeeze", "plan", "run")),
                         ("disconnected", ("mesh", "sample", "squeeze", "shake", "plan", "run")),
                         ("degenerate", ("mesh", "sample", "squeeze")),
                         ("collapsed", ("mesh", "sample")), ("nan", ("mesh", "squeeze")),
                         ("triangles-only", ("mesh", "sample", "plan")),
                         ("duplicated-tet", ("mesh", "sample"))):
    for _i, _command in enumerate(_commands):
        _suffix = (".msh", ".vtu", ".tet", ".vtk")[_i % 4] if _kind != "triangles-only" \
            else ".msh"
        if _kind == "nan" and _suffix == ".tet":
            _suffix = ".vtu"
        _make, _outputs = READERS[_command]
        case(f"{_command}-{_kind}{_suffix}", _command,
             lambda t, k=_kind, s=_suffix, m=_make: m(t, _geometry(k, s)(t)),
             GEOMETRY_MATCH[_kind], _outputs)

case("sample-tet-ids-1-based", "sample",
     lambda t: READERS["sample"][0](t, _tet_text(t, one_based=True)), r"ids\.tet.*1-based",
     ("g.h5",))
case("sample-tet-ids-out-of-range", "sample",
     lambda t: READERS["sample"][0](t, _tet_text(t, shift=50)), r"ids\.tet.*vertex ids span",
     ("g.h5",))
case("mesh-tet-bad-line", "mesh",
     lambda t: ["mesh", write_bytes(t, "ids.tet", b"v 0 0 0\nq 1 2 3\n"), "-o",
                str(t / "out.msh")], r"ids\.tet:2: expected", ("out.msh",))
case("sample-surface-as-tet-mesh", "sample",
     lambda t: READERS["sample"][0](t, surface(t, "s.obj")), r"s\.obj.*(surface|suffix)",
     ("g.h5",))


def _tet_text(t: Path, one_based=False, shift=0) -> str:
    box = tiny_box()
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in box.rest_positions.tolist()]
    lines += ["t " + " ".join(str(i + (1 if one_based else 0) + shift) for i in tet)
              for tet in box.tets.tolist()]
    path = t / "ids.tet"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


# Surfaces: empty, garbage, open, millimetres, flat, faceless.
def _surface(kind: str, suffix: str):
    def build(t: Path) -> str:
        name = f"surf{suffix}"
        if kind == "empty":
            return write_bytes(t, name, b"")
        if kind == "garbage":
            return write_bytes(t, name, GARBAGE)
        if kind == "open":
            return surface(t, name, drop=3)
        if kind == "millimetres":
            return surface(t, name, scale=1000.0)
        if kind == "flat":
            return flat_surface(t, name)
        raise AssertionError(kind)
    return build


SURFACE_MATCH = {"empty": r"surf\.", "garbage": r"surf\.", "open": r"surf\..*not watertight",
                 "millimetres": r"surf\..*across.*--scale",
                 "flat": r"surf\..*(zero volume|watertight|faces)"}
for _suffix in SURFACE_FORMATS:
    for _kind in SURFACE_MATCH:
        case(f"mesh-surface{_suffix}-{_kind}", "mesh",
             lambda t, k=_kind, s=_suffix: ["mesh", _surface(k, s)(t), "-o", str(t / "out.msh"),
                                            "--method", "gmsh"],
             SURFACE_MATCH[_kind], ("out.msh",))
    case(f"plan-surface{_suffix}-garbage", "plan",
         lambda t, s=_suffix: READERS["plan"][0](t, _surface("garbage", s)(t)), r"surf\.",
         ("plan",))
case("plan-surface-open", "plan", lambda t: READERS["plan"][0](t, _surface("open", ".stl")(t)),
     r"surf\.stl.*not watertight", ("plan",))
case("mesh-obj-without-faces", "mesh",
     lambda t: ["mesh", write_bytes(t, "surf.obj", b"v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\n"),
                "-o", str(t / "out.msh")], r"surf\.obj.*(no faces|cannot read)", ("out.msh",))

# Point clouds.
_CLOUDS = {
    "xyz-garbage": ("c.xyz", b"one two three\nfour five six\n", r"c\.xyz"),
    "xyz-two-columns": ("c.xyz", b"0 0\n1 1\n2 2\n", r"c\.xyz.*(columns|cannot read)"),
    "xyz-nan": ("c.xyz", b"".join(b"%d 0 nan\n" % i for i in range(150)), r"c\.xyz.*nan"),
    "xyz-too-few": ("c.xyz", b"".join(b"0.0%d 0.01 0.02\n" % i for i in range(10)),
                    r"at least 100 points"),
    "pcd-binary": ("c.pcd", b"VERSION .7\nFIELDS x y z\nDATA binary\n" + GARBAGE[:64],
                   r"c\.pcd.*binary.*ascii"),
    "pcd-no-data": ("c.pcd", b"VERSION .7\nFIELDS x y z\n", r"c\.pcd.*no DATA"),
    "pcd-no-xyz": ("c.pcd", b"FIELDS a b c\nDATA ascii\n1 2 3\n4 5 6\n", r"c\.pcd.*x, y, z"),
    "pcd-short-rows": ("c.pcd", b"FIELDS x y z nx\nDATA ascii\n1 2\n3 4\n", r"c\.pcd"),
    "ply-points-too-few": ("c.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                           b"property float y\nproperty float z\nend_header\n0 0 0\n0.03 0 0\n"
                           b"0 0.03 0\n", r"at least 100 points"),
}
for _name, (_file, _data, _match) in _CLOUDS.items():
    case(f"mesh-cloud-{_name}", "mesh",
         lambda t, f=_file, d=_data: ["mesh", write_bytes(t, f, d), "-o", str(t / "out.msh")],
         _match, ("out.msh",))

# Grasp files (squeeze --grasps, shake --grasps).
_GRASPS = {
    "h5-empty": (lambda t: write_bytes(t, "grasps.h5", b""), r"grasps\.h5.*HDF5"),
    "h5-garbage": (lambda t: write_bytes(t, "grasps.h5", GARBAGE), r"grasps\.h5.*HDF5"),
    "h5-truncated": (lambda t: cut(grasp_h5(t, poses=np.tile(GOOD_POSES, (200, 1)))),
                     r"grasps\.h5"),
    "h5-no-poses": (lambda t: grasp_h5(t, poses=GOOD_POSES, dataset="grasps"),
                    r"grasps\.h5.*no 'poses'"),
    "h5-poses-strings": (lambda t: grasp_h5(t, poses=np.array([b"a", b"b"])),
                         r"grasps\.h5.*not numbers"),
    "h5-poses-group": (lambda t: grasp_h5(t, group=True), r"grasps\.h5.*group"),
    "h5-short-rows": (lambda t: grasp_h5(t, poses=np.zeros((3, 5))), r"grasps\.h5.*\(N, 7\)"),
    "h5-nan-row": (lambda t: grasp_h5(t, poses=[[0, 0.1, 0, np.nan, 1, 0, 0]]),
                   r"grasps\.h5.*nan"),
    "h5-not-unit-quaternion": (lambda t: grasp_h5(t, poses=[[0, 0.1, 0, 2, 2, 0, 0]]),
                               r"grasps\.h5.*quaternion"),
    "h5-version-text": (lambda t: grasp_h5(t, poses=GOOD_POSES,
                                           attrs={"format": "softgrasp.grasps",
                                                  "version": "one"}),
                        r"grasps\.h5.*version"),
    "h5-3d": (lambda t: grasp_h5(t, poses=np.zeros((2, 7, 2))), r"grasps\.h5.*shape"),
    "json-empty": (lambda t: grasp_json(t, ""), r"grasps\.json.*JSON"),
    "json-garbage": (lambda t: write_bytes(t, "grasps.json", GARBAGE), r"grasps\.json.*JSON"),
    "json-invalid": (lambda t: grasp_json(t, '{"poses": [[0, 0.1'), r"grasps\.json.*JSON"),
    "json-no-poses": (lambda t: grasp_json(t, {"grasps": GOOD_POSES}),
                      r"grasps\.json.*no 'poses'"),
    "json-version-text": (lambda t: grasp_json(t, {"version": "one", "poses": GOOD_POSES}),
                          r"grasps\.json.*version"),
    "json-version-2": (lambda t: grasp_json(t, {"version": 2, "poses": GOOD_POSES}),
                       r"grasps\.json.*version 2"),
    "json-poses-strings": (lambda t: grasp_json(t, {"poses": [["a"] * 7]}),
                           r"grasps\.json.*rows of 7 numbers"),
    "json-ragged": (lambda t: grasp_json(t, [[0, 0.1, 0, 1], [0, 0, 0, 1, 0, 0, 0]]),
                    r"grasps\.json.*7 numbers"),
    "json-nan": (lambda t: grasp_json(t, '[[0, 0.1, 0, NaN, 1, 0, 0]]'), r"grasps\.json.*nan"),
    "json-a-number": (lambda t: grasp_json(t, "5"), r"grasps\.json.*shape"),
}
for _name, (_make, _match) in _GRASPS.items():
    case(f"squeeze-grasps-{_name}", "squeeze",
         lambda t, m=_make: ["squeeze", "builtin:cylinder", "--grasps", m(t), "--out",
                             str(t / "t.h5"), "--no-progress"], _match, ("t.h5",))
for _name in ("h5-poses-group", "json-invalid", "h5-short-rows"):
    case(f"shake-grasps-{_name}", "shake",
         lambda t, m=_GRASPS[_name][0]: ["shake", "builtin:cylinder", "--grasps", m(t), "--out",
                                         str(t / "t.h5"), "--no-progress"],
         _GRASPS[_name][1], ("t.h5", "t.shake.json"))
case("squeeze-grasps-index-out-of-range", "squeeze",
     lambda t: ["squeeze", "builtin:cylinder", "--grasps", grasp_json(t, GOOD_POSES), "--index",
                "5", "--out", str(t / "t.h5"), "--no-progress"], r"--index 5 is outside",
     ("t.h5",))
case("squeeze-grasps-missing", "squeeze",
     lambda t: ["squeeze", "builtin:cylinder", "--grasps", str(t / "nosuch.h5"), "--out",
                str(t / "t.h5"), "--no-progress"], r"nosuch\.h5.*no such file", ("t.h5",))
case("squeeze-grasps-folder", "squeeze",
     lambda t: ["squeeze", "builtin:cylinder", "--grasps", str(_mkdir(t / "g.json")), "--out",
                str(t / "t.h5"), "--no-progress"], r"g\.json.*folder", ("t.h5",))


def _mkdir(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


# Trajectories (metrics).
def _set(key, value):
    def change(flat):
        flat[key] = np.asarray(value)
    return change


def _drop(key):
    def change(flat):
        flat.pop(key)
    return change


def _shorten(key):
    def change(flat):
        flat[key] = flat[key][:-3]
    return change


_TRAJECTORIES = {
    "npz-empty": (lambda t: write_bytes(t, "traj.npz", b""), r"traj\.npz"),
    "npz-garbage": (lambda t: write_bytes(t, "traj.npz", GARBAGE), r"traj\.npz"),
    "npz-truncated": (lambda t: cut(trajectory_file(t)), r"traj\.npz"),
    "npz-version-text": (lambda t: trajectory_file(t, change=_set("version", "one")),
                         r"traj\.npz.*version|traj\.npz.*not a valid"),
    "npz-version-future": (lambda t: trajectory_file(t, change=_set("version", 99)),
                           r"traj\.npz.*version 99"),
    "npz-metadata-garbage": (lambda t: trajectory_file(t, change=_set("metadata_json", "{x")),
                             r"traj\.npz.*not a valid"),
    "npz-short-points": (lambda t: trajectory_file(t, change=_shorten("frames/points")),
                         r"traj\.npz.*(corrupt|not a valid)"),
    "npz-short-normals": (lambda t: trajectory_file(t, change=_shorten("frames/normals")),
                          r"traj\.npz.*(corrupt|not a valid)"),
    "npz-short-time": (lambda t: trajectory_file(t, change=_shorten("frames/time")),
                       r"traj\.npz.*(corrupt|not a valid)"),
    "npz-no-format": (lambda t: trajectory_file(t, change=_drop("format")),
                      r"traj\.npz.*no 'format'"),
    "npz-wrong-format": (lambda t: trajectory_file(t, change=_set("format", "other")),
                         r"traj\.npz.*format 'other'"),
    "npz-torque-scale-text": (lambda t: trajectory_file(t, change=_set("torque_scale", "L")),
                              r"traj\.npz"),
    "h5-empty": (lambda t: write_bytes(t, "traj.h5", b""), r"traj\.h5"),
    "h5-garbage": (lambda t: write_bytes(t, "traj.h5", GARBAGE), r"traj\.h5"),
    "h5-version-text": (lambda t: trajectory_file(t, ".h5", change=_set("version", "one")),
                        r"traj\.h5"),
    "h5-metadata-garbage": (lambda t: trajectory_file(t, ".h5",
                                                      change=_set("metadata_json", "[1,")),
                            r"traj\.h5.*not a valid"),
    "h5-short-forces": (lambda t: trajectory_file(t, ".h5",
                                                  change=_shorten("frames/normal_forces")),
                        r"traj\.h5.*(corrupt|not a valid)"),
    "unknown-suffix": (lambda t: write_bytes(t, "traj.txt", b"hello"),
                       r"traj\.txt.*(\.h5|extension)"),
    "missing": (lambda t: str(t / "nosuch.npz"), r"nosuch\.npz"),
    "folder": (lambda t: str(_mkdir(t / "traj.npz")), r"traj\.npz"),
}
for _name, (_make, _match) in _TRAJECTORIES.items():
    case(f"metrics-trajectory-{_name}", "metrics", lambda t, m=_make: ["metrics", m(t)], _match)
case("metrics-target-force-never-reached", "metrics",
     lambda t: ["metrics", trajectory_file(t), "--target-force", "1e6"],
     r"no frame .* reaches a squeeze force of 1000000")
case("metrics-grip-force-never-reached", "metrics",
     lambda t: ["metrics", trajectory_file(t), "--grip-force", "1e6"],
     r"no frame .* reaches a grip force of 1000000.*--grip-force")

# Configurations (run).
_CONFIGS = {
    "empty": ("", r"no experiment name", False),
    "no-name": ("objects = [\"box\"]\n", r"no experiment name", False),
    "invalid-toml": ("name = [", r"not valid TOML", False),
    "unknown-key": ("speed = 3\n", r"unknown key.*speed", True),
    "unknown-section-key": ("[material]\nyoungs = 1\n", r"unknown key.*youngs", True),
    "section-not-table": ("squeeze = 3\n", r"squeeze.*table", True),
    "grasps-text": ('name = "monotonicity"\ngrasps_per_object = "many"\n', r"grasps_per_object",
                    False),
    "grasps-zero": ('name = "monotonicity"\nobjects = ["box"]\ngrasps_per_object = 0\n',
                    r"grasps_per_object.*got 0", False),
    "seed-negative": ("seed = -1\n", r"seed.*got -1", True),
    "seed-float": ("seed = 1.5\n", r"seed.*integer", True),
    "workers-negative": ('name = "monotonicity"\nobjects = ["box"]\nworkers = -1\n',
                         r"workers.*got -1", False),
    "window-zero": ("[analysis]\nwindow = 0\n", r"analysis\.window.*got 0", True),
    "bootstrap-negative": ("[analysis]\nbootstrap = -5\n", r"analysis\.bootstrap", True),
    "confidence-one": ("[analysis]\nconfidence = 1.0\n", r"analysis\.confidence", True),
    "gs-ties-unknown": ("[analysis]\ngs_ties = \"random\"\n", r"analysis\.gs_ties", True),
    "steps-float-huge": ("[squeeze]\nsteps = 1e19\n", r"squeeze\.steps.*integer", True),
    "steps-int-huge": ("[squeeze]\nsteps = 10000000000000000000\n",
                       r"squeeze\.steps.*\[1, 1000\]", True),
    "steps-zero": ("[squeeze]\nsteps = 0\n", r"squeeze\.steps", True),
    "youngs-negative": ("[material]\nyoungs_modulus = -2e5\n", r"youngs_modulus", True),
    "poisson-half": ("[material]\npoisson_ratio = 0.5\n", r"poisson_ratio", True),
    "density-zero": ("[material]\ndensity = 0\n", r"density", True),
    "density-nan": ("[material]\ndensity = nan\n", r"density.*finite|density.*nan", True),
    "target-force-inf": ("[squeeze]\ntarget_force = inf\n", r"target_force.*inf", True),
    "target-force-negative": ("[squeeze]\ntarget_force = -1.0\n", r"target_force", True),
    "force-levels-zero": ("[squeeze]\nforce_levels = [0.0, 1.0]\n[shake]\nenabled = false\n",
                          r"force_levels", True),
    "force-levels-with-shake": ("[squeeze]\nforce_levels = [1.0, 2.0]\n[shake]\nenabled = true\n",
                                r"force_levels.*shake", True),
    "edge-count-zero": ("[metrics]\nedge_count = 0\n", r"metrics\.edge_count", True),
    "friction-nan": ("[metrics]\nfriction = nan\n", r"metrics\.friction", True),
    "friction-zero": ("[metrics]\nfriction = 0.0\n", r"metrics\.friction", True),
    "budget-b3": ("[metrics]\nbudget = \"B3\"\n", r"metrics\.budget", True),
    "budget-unknown": ("[metrics]\nbudget = \"B7\"\n", r"metrics\.budget", True),
    "reference-unknown": ("[metrics]\nreference = \"hand\"\n", r"metrics\.reference", True),
    "shake-resolution-zero": ("[shake]\nenabled = true\nresolution = 0.0\n",
                              r"shake\.resolution", True),
    "shake-criterion-unknown": ("[shake]\nenabled = true\ncriterion = \"wobble\"\n",
                                r"shake\.criterion", True),
    "shake-relative-resolution-one": ("[shake]\nenabled = true\nrelative_resolution = 1.0\n",
                                      r"shake\.relative_resolution", True),
    "shake-time-step-zero": ("[shake]\nenabled = true\ntime_step = 0.0\n",
                             r"shake\.time_step", True),
    "objects-empty": ('name = "monotonicity"\nobjects = []\n', r"objects = \[\] names no", False),
    "objects-unknown": ('name = "monotonicity"\nobjects = ["teapot"]\n', r"teapot", False),
    "objects-duplicate": ('name = "monotonicity"\nobjects = ["box", "box"]\n',
                          r"objects repeats", False),
    "objects-not-list": ('name = "monotonicity"\nobjects = "box"\n', r"objects must be a list",
                         False),
    "resolution-unknown": ("resolution = \"ultra\"\n", r"resolution.*ultra", True),
    "name-unknown": ('name = "shake_everything"\n', r"name must be one of", False),
    "timing-resolutions-empty": ('name = "timing"\nobjects = ["box"]\n[timing]\nresolutions = []'
                                 '\n', r"timing\.resolutions is empty", False),
    "plan-metric-unknown": ("[plan]\nmetric = \"speed\"\n", r"plan\.metric", True),
    "plan-quality-negative": ("[plan]\nquality = -1.0\n", r"plan\.quality", True),
    "plan-top-zero": ("[plan]\ntop = 0\n", r"plan\.top", True),
    "sweep-object-unknown": ('name = "force_sweep"\nobjects = ["box"]\n[sweep]\nobject = "pear"\n',
                             r"sweep\.object", False),
    "mesh-missing": ('name = "monotonicity"\nmesh = "nosuch.msh"\n', r"nosuch\.msh", False),
    "plan-max-stress-negative": ("[plan]\nmax_stress = -1.0\n", r"plan\.max_stress", True),
    "planning-without-shake": ('name = "planning"\nobjects = ["box"]\n[shake]\nenabled = false\n',
                               r"planning.*shake\.enabled = true", False),
    "planning-metric-unknown": ('name = "planning"\nobjects = ["box"]\n[planning]\n'
                                'metrics = ["speed"]\n', r"planning\.metrics", False),
    "planning-shake-level-zero": ('name = "planning"\nobjects = ["box"]\n[planning]\n'
                                  'shake_levels = [0.0]\n', r"planning\.shake_levels", False),
}
for _name, (_text, _match, _base) in _CONFIGS.items():
    case(f"run-config-{_name}", "run",
         lambda t, x=_text, b=_base: ["run", toml(t, x, base=b), "--out-dir", str(t / "run"),
                                      "--no-progress"], _match, ("run",))
case("run-config-not-utf8", "run",
     lambda t: ["run", write_bytes(t, "exp.toml", b'name = "mono\xff\xfe"\n'), "--out-dir",
                str(t / "run")], r"exp\.toml.*UTF-8", ("run",))
case("run-config-folder", "run",
     lambda t: ["run", str(_mkdir(t / "exp.toml")), "--out-dir", str(t / "run")],
     r"exp\.toml.*folder", ("run",))
case("run-config-missing", "run",
     lambda t: ["run", str(t / "nosuch.toml"), "--out-dir", str(t / "run")],
     r"nosuch\.toml", ("run",))
case("run-unknown-experiment", "run",
     lambda t: ["run", "shake_everything", "--out-dir", str(t / "run")],
     r"shake_everything.*neither", ("run",))
case("run-every-grasp-fails", "run",
     lambda t: ["run", toml(t, ""), "--grasps", "2", "--out-dir", str(t / "run"),
                "--no-progress"],
     r"every grasp failed.*diverged 2", (), simulate="diverge")
case("plan-every-grasp-fails", "plan",
     lambda t: ["plan", "builtin:box", "--candidates", "2", "--steps", "2", "--workers", "1",
                "--out", str(t / "plan"), "--no-progress"], r"every grasp failed", (),
     simulate="diverge")

# Bad numbers and names on the command line.
_CYL = ["builtin:cylinder", "--pose", *POSE]
_NUMBERS = {
    "shake-workers-zero": ("shake", [*_CYL, "--workers", "0"], r"--workers.*got '0'"),
    "shake-workers-negative": ("shake", [*_CYL, "--workers", "-1"], r"--workers.*got '-1'"),
    "shake-max-acceleration-zero": ("shake", [*_CYL, "--max-acceleration", "0"],
                                    r"--max-acceleration"),
    "shake-resolution-negative": ("shake", [*_CYL, "--resolution", "-0.5"], r"--resolution"),
    "shake-relative-resolution-one": ("shake", [*_CYL, "--relative-resolution", "1"],
                                      r"--relative-resolution"),
    "shake-criterion-unknown": ("shake", [*_CYL, "--criterion", "wobble"], r"--criterion"),
    "shake-time-step-zero": ("shake", [*_CYL, "--time-step", "0"], r"--time-step"),
    "squeeze-youngs-negative": ("squeeze", [*_CYL, "--youngs-modulus", "-2e5"],
                                r"--youngs-modulus.*-200000"),
    "squeeze-youngs-negative-equals": ("squeeze", [*_CYL, "--youngs-modulus=-2e5"],
                                       r"--youngs-modulus.*-200000"),
    "squeeze-youngs-text": ("squeeze", [*_CYL, "--youngs-modulus", "soft"],
                            r"--youngs-modulus.*'soft'"),
    "squeeze-poisson-half": ("squeeze", [*_CYL, "--poisson-ratio", "0.5"], r"--poisson-ratio"),
    "squeeze-density-zero": ("squeeze", [*_CYL, "--density", "0"], r"--density"),
    "squeeze-density-inf": ("squeeze", [*_CYL, "--density", "inf"], r"--density.*finite"),
    "squeeze-steps-zero": ("squeeze", [*_CYL, "--steps", "0"], r"--steps"),
    "squeeze-steps-huge": ("squeeze", [*_CYL, "--steps", "10000000000000000000"], r"--steps"),
    "squeeze-steps-exponent": ("squeeze", [*_CYL, "--steps", "1e19"], r"--steps.*integer"),
    "squeeze-force-negative": ("squeeze", [*_CYL, "--force", "-1"], r"--force"),
    "squeeze-force-nan": ("squeeze", [*_CYL, "--force", "nan"], r"--force.*finite"),
    "squeeze-friction-zero": ("squeeze", [*_CYL, "--friction", "0"], r"--friction"),
    "squeeze-pose-nan": ("squeeze", ["builtin:cylinder", "--pose", "nan", *POSE[1:]],
                         r"--pose.*finite"),
    "squeeze-pose-zero-quaternion": ("squeeze", ["builtin:cylinder", "--pose", "0", "0.1", "0",
                                                 "0", "0", "0", "0"], r"quaternion"),
    "squeeze-pose-short": ("squeeze", ["builtin:cylinder", "--pose", "0", "0.1"], r"--pose"),
    "squeeze-index-negative": ("squeeze", ["builtin:cylinder", "--grasps", "g.json", "--index",
                                           "-1"], r"--index"),
    "squeeze-mesh-missing": ("squeeze", ["nosuch.msh", "--pose", *POSE], r"nosuch\.msh"),
    "squeeze-out-suffix": ("squeeze", [*_CYL, "--out", "t.txt"], r"--out.*t\.txt.*suffix"),
    "mesh-target-vertices-zero": ("mesh", ["box", "-o", "out.msh", "--target-vertices", "0"],
                                  r"--target-vertices"),
    "mesh-edge-length-negative": ("mesh", ["box", "-o", "out.msh", "--edge-length", "-1"],
                                  r"--edge-length"),
    "mesh-scale-zero": ("mesh", ["box", "-o", "out.msh", "--scale", "0"], r"--scale"),
    "mesh-density-negative": ("mesh", ["box", "-o", "out.msh", "--density", "-5"], r"--density"),
    "mesh-output-suffix": ("mesh", ["box", "-o", "out.obj"], r"out\.obj.*suffix"),
    "mesh-input-unknown": ("mesh", ["teapot", "-o", "out.msh"], r"teapot"),
    "mesh-input-suffix": ("mesh", ["x.foo", "-o", "out.msh"], r"x\.foo"),
    "objects-density-zero": ("objects", ["--density", "0"], r"--density"),
    "sample-count-zero": ("sample", ["box", "-o", "g.h5", "-n", "0"], r"--count"),
    "sample-seed-negative": ("sample", ["box", "-o", "g.h5", "--seed", "-1"], r"--seed"),
    "sample-rolls-zero": ("sample", ["box", "-o", "g.h5", "--rolls", "0"], r"--rolls"),
    "sample-friction-nan": ("sample", ["box", "-o", "g.h5", "--friction", "nan"], r"--friction"),
    "sample-output-suffix": ("sample", ["box", "-o", "g.txt"], r"g\.txt"),
    "sample-mesh-missing": ("sample", ["nosuch.msh", "-o", "g.h5"], r"nosuch\.msh"),
    "plan-quality-nan": ("plan", ["box", "--quality", "nan", "--out", "plan"], r"--quality"),
    "plan-quality-zero": ("plan", ["box", "--quality", "0", "--out", "plan"], r"--quality"),
    "plan-candidates-zero": ("plan", ["box", "--candidates", "0", "--out", "plan"],
                             r"--candidates"),
    "plan-top-zero": ("plan", ["box", "--top", "0", "--out", "plan"], r"--top"),
    "plan-steps-zero": ("plan", ["box", "--steps", "0", "--out", "plan"], r"--steps"),
    "plan-workers-negative": ("plan", ["box", "--workers", "-1", "--out", "plan"],
                              r"--workers"),
    "plan-target-vertices-zero": ("plan", ["box", "--target-vertices", "0", "--out", "plan"],
                                  r"--target-vertices"),
    "plan-mesh-missing": ("plan", ["nosuch.obj", "--out", "plan"], r"nosuch\.obj"),
    "plan-max-stress-negative": ("plan", ["box", "--max-stress", "-5", "--out", "plan"],
                                 r"--max-stress"),
    "plan-max-deformation-nan": ("plan", ["box", "--max-deformation", "nan", "--out", "plan"],
                                 r"--max-deformation"),
    "run-planning-no-shake": ("run", ["planning_ci", "--no-shake", "--out-dir", "run"],
                              r"planning.*shake"),
    "metrics-target-force-zero": ("metrics", ["x.npz", "--target-force", "0"],
                                  r"--target-force"),
    "metrics-edges-two": ("metrics", ["x.npz", "--edges", "2"], r"--edges"),
    "metrics-friction-nan": ("metrics", ["x.npz", "--friction", "nan"], r"--friction"),
    "run-grasps-zero": ("run", ["ci_small", "--grasps", "0", "--out-dir", "run"], r"--grasps"),
    "run-seed-negative": ("run", ["ci_small", "--seed", "-1", "--out-dir", "run"], r"--seed"),
    "run-workers-negative": ("run", ["ci_small", "--workers", "-1", "--out-dir", "run"],
                             r"--workers"),
    "run-objects-comma": ("run", ["ci_small", "--objects", ",", "--out-dir", "run"],
                          r"--objects.*names no object"),
    "run-objects-unknown": ("run", ["ci_small", "--objects", "box,teapot", "--out-dir", "run"],
                            r"teapot"),
    "run-shake-resolution-zero": ("run", ["ci_small", "--shake-resolution", "0", "--out-dir",
                                          "run"], r"--shake-resolution"),
    "demo-candidates-zero": ("demo", ["--candidates", "0", "--out", "demo"], r"--candidates"),
    "demo-workers-negative": ("demo", ["--workers", "-3", "--out", "demo"], r"--workers"),
}
# The options of scans (units, pose, meshing, sampler widths, plan's sampler): bad values.
_NUMBERS.update({
    "mesh-scale-nan": ("mesh", ["box", "-o", "out.msh", "--scale", "nan"], r"--scale.*finite"),
    "mesh-scale-negative": ("mesh", ["box", "-o", "out.msh", "--scale", "-0.001"],
                            r"--scale.*> 0.*-0\.001"),
    "mesh-scale-inf": ("mesh", ["box", "-o", "out.msh", "--scale", "inf"], r"--scale.*finite"),
    "mesh-scale-text": ("mesh", ["box", "-o", "out.msh", "--scale", "mm"], r"--scale.*'mm'"),
    "mesh-builtin-scale-huge": ("mesh", ["box", "-o", "out.msh", "--scale", "100"],
                                r"box x 100.*over 0\.5 m.*--assume-metres"),
    "mesh-up-unknown": ("mesh", ["box", "-o", "out.msh", "--up", "w"],
                        r"--up.*invalid choice.*'w'"),
    "mesh-up-sign-only": ("mesh", ["box", "-o", "out.msh", "--up", "-"], r"--up"),
    "mesh-target-vertices-below": ("mesh", ["box", "-o", "out.msh", "--target-vertices", "49"],
                                   r"--target-vertices.*\[50, 200000\].*'49'"),
    "mesh-target-vertices-huge": ("mesh", ["box", "-o", "out.msh", "--target-vertices",
                                           "10000000"], r"--target-vertices.*\[50, 200000\]"),
    "mesh-target-vertices-text": ("mesh", ["box", "-o", "out.msh", "--target-vertices", "many"],
                                  r"--target-vertices.*integer.*'many'"),
    "mesh-target-vertices-float": ("mesh", ["box", "-o", "out.msh", "--target-vertices",
                                            "1.5e3"], r"--target-vertices.*integer"),
    "mesh-size-both": ("mesh", ["box", "-o", "out.msh", "--target-vertices", "300",
                                "--edge-length", "0.01"], r"--edge-length.*not allowed with"),
    "mesh-edge-length-nan": ("mesh", ["box", "-o", "out.msh", "--edge-length", "nan"],
                             r"--edge-length.*finite"),
    "mesh-edge-length-zero": ("mesh", ["box", "-o", "out.msh", "--edge-length", "0"],
                              r"--edge-length.*> 0"),
    "mesh-max-surface-error-zero": ("mesh", ["box", "-o", "out.msh", "--max-surface-error", "0"],
                                    r"--max-surface-error.*> 0"),
    "mesh-max-surface-error-over-one": ("mesh", ["box", "-o", "out.msh", "--max-surface-error",
                                                 "2"], r"--max-surface-error.*\(0, 1\]"),
    "mesh-max-surface-error-nan": ("mesh", ["box", "-o", "out.msh", "--max-surface-error",
                                            "nan"], r"--max-surface-error.*finite"),
    "mesh-close-holes-negative": ("mesh", ["box", "-o", "out.msh", "--close-holes", "-1"],
                                  r"--close-holes.*'-1'"),
    "mesh-close-holes-two": ("mesh", ["box", "-o", "out.msh", "--close-holes", "2"],
                             r"--close-holes.*>= 3"),
    "mesh-close-holes-text": ("mesh", ["box", "-o", "out.msh", "--close-holes", "all"],
                              r"--close-holes.*'all'"),
    "mesh-method-unknown": ("mesh", ["box", "-o", "out.msh", "--method", "tetgen"],
                            r"--method.*invalid choice.*'tetgen'"),
    "mesh-reconstruction-unknown": ("mesh", ["box", "-o", "out.msh", "--reconstruction",
                                             "alpha"], r"--reconstruction.*invalid choice"),
    "sample-scale-zero": ("sample", ["box", "-o", "g.h5", "--scale", "0"], r"--scale.*> 0"),
    "sample-builtin-scale-tiny": ("sample", ["box", "-o", "g.h5", "--scale", "0.01"],
                                  r"box x 0\.01.*under 10 mm.*--assume-metres"),
    "sample-min-width-negative": ("sample", ["box", "-o", "g.h5", "--min-width", "-0.001"],
                                  r"--min-width.*\[0, 0\.08\)"),
    "sample-min-width-wider-than-gripper": ("sample", ["box", "-o", "g.h5", "--min-width",
                                                       "0.1"], r"--min-width.*80 mm"),
    "sample-min-width-nan": ("sample", ["box", "-o", "g.h5", "--min-width", "nan"],
                             r"--min-width.*finite"),
    "sample-rolls-huge": ("sample", ["box", "-o", "g.h5", "--rolls", "100000"], r"--rolls"),
    "squeeze-scale-nan": ("squeeze", [*_CYL, "--scale", "nan"], r"--scale.*finite"),
    "squeeze-builtin-scale-tiny": ("squeeze", [*_CYL, "--scale", "0.001"],
                                   r"cylinder x 0\.001.*under 10 mm.*--scale"),
    "shake-scale-negative": ("shake", [*_CYL, "--scale", "-1"], r"--scale"),
    "plan-scale-negative": ("plan", ["box", "--scale", "-1", "--out", "plan"], r"--scale"),
    "plan-builtin-scale-huge": ("plan", ["box", "--scale", "100", "--out", "plan"],
                                r"box x 100.*over 0\.5 m"),
    "plan-up-unknown": ("plan", ["box", "--up", "sideways", "--out", "plan"],
                        r"--up.*invalid choice.*'sideways'"),
    "plan-rolls-zero": ("plan", ["box", "--rolls", "0", "--out", "plan"], r"--rolls.*'0'"),
    "plan-rolls-huge": ("plan", ["box", "--rolls", "1000", "--out", "plan"],
                        r"--rolls.*\[1, 360\]"),
    "plan-edge-length-zero": ("plan", ["box", "--edge-length", "0", "--out", "plan"],
                              r"--edge-length"),
    "plan-max-surface-error-nan": ("plan", ["box", "--max-surface-error", "nan", "--out",
                                            "plan"], r"--max-surface-error"),
    "plan-close-holes-two": ("plan", ["box", "--close-holes", "2", "--out", "plan"],
                             r"--close-holes"),
    "plan-youngs-negative": ("plan", ["box", "--youngs-modulus", "-2e5", "--out", "plan"],
                             r"--youngs-modulus.*-200000"),
    "plan-poisson-half": ("plan", ["box", "--poisson-ratio", "0.5", "--out", "plan"],
                          r"--poisson-ratio"),
    "plan-friction-zero": ("plan", ["box", "--friction", "0", "--out", "plan"], r"--friction"),
    "metrics-grip-force-zero": ("metrics", ["x.npz", "--grip-force", "0"], r"--grip-force"),
    "metrics-grip-force-nan": ("metrics", ["x.npz", "--grip-force", "nan"],
                               r"--grip-force.*finite"),
    "metrics-target-and-grip-force": ("metrics", ["x.npz", "--target-force", "1",
                                                  "--grip-force", "1"],
                                      r"--grip-force.*not allowed with.*--target-force"),
})
_NUMBER_OUTPUTS = {"squeeze": ("t.h5",), "shake": ("t.h5", "t.shake.json"),
                   "mesh": ("out.msh", "out.obj"), "sample": ("g.h5", "g.txt"), "plan": ("plan",),
                   "run": ("run",), "demo": ("demo",), "objects": (), "metrics": ()}
for _name, (_command, _argv, _match) in _NUMBERS.items():
    def _build(t, command=_command, argv=_argv):
        argv = list(argv)
        if command in ("squeeze", "shake") and "--out" not in argv:
            argv += ["--out", str(t / "t.h5"), "--no-progress"]
        if "g.json" in argv:
            grasp_json(t, GOOD_POSES, "g.json")
            argv = [str(t / "g.json") if a == "g.json" else a for a in argv]
        if command == "metrics":
            argv[0] = trajectory_file(t, name="x")
        return [command, *[str(t / a) if a in ("out.msh", "out.obj", "g.h5", "g.txt", "plan",
                                                "run", "demo", "t.txt") else a for a in argv]]
    case(f"args-{_name}", _command, _build, _match, _NUMBER_OUTPUTS[_command])


# Scan inputs: a --scale that makes a file implausible, two bodies from one surface, plan's
# grasp file (plan --grasps, and plan.grasps in a configuration).
case("sample-file-scale-huge", "sample",
     lambda t: ["sample", write_mesh(t, "box.msh"), "-o", str(t / "g.h5"), "--scale", "1000"],
     r"box\.msh.*over 0\.5 m.*--scale", ("g.h5",))
case("squeeze-file-scale-tiny", "squeeze",
     lambda t: ["squeeze", write_mesh(t, "box.msh"), "--pose", *POSE, "--scale", "0.01",
                "--out", str(t / "t.h5")], r"box\.msh.*under 10 mm.*--scale", ("t.h5",))
case("plan-file-scale-huge", "plan",
     lambda t: ["plan", write_mesh(t, "box.msh"), "--scale", "1000", "--out", str(t / "plan"),
                "--candidates", "2", "--workers", "1"], r"box\.msh.*over 0\.5 m", ("plan",))


def two_spheres(tmp: Path, name: str = "two.obj") -> str:
    """One surface file holding two separate closed spheres (two bodies once meshed)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    other = sphere.copy()
    other.apply_translation([0.06, 0.0, 0.0])
    path = tmp / name
    trimesh.util.concatenate([sphere, other]).export(path)
    return str(path)


case("mesh-surface-two-bodies", "mesh",
     lambda t: ["mesh", two_spheres(t), "-o", str(t / "out.msh"), "--edge-length", "0.008"],
     r"two\.obj.*2 disconnected bodies.*--allow-disconnected", ("out.msh",))
for _name in ("h5-empty", "h5-garbage", "h5-no-poses", "h5-poses-group", "h5-short-rows",
              "h5-nan-row", "h5-not-unit-quaternion", "json-invalid", "json-version-2",
              "json-ragged", "json-a-number"):
    case(f"plan-grasps-{_name}", "plan",
         lambda t, m=_GRASPS[_name][0]: ["plan", "builtin:box", "--grasps", m(t), "--out",
                                         str(t / "plan"), "--workers", "1"],
         _GRASPS[_name][1], ("plan",))
case("plan-grasps-missing", "plan",
     lambda t: ["plan", "builtin:box", "--grasps", str(t / "nosuch.h5"), "--out",
                str(t / "plan")], r"nosuch\.h5.*no such file", ("plan",))
case("plan-grasps-folder", "plan",
     lambda t: ["plan", "builtin:box", "--grasps", str(_mkdir(t / "g.json")), "--out",
                str(t / "plan")], r"g\.json.*folder", ("plan",))
case("plan-grasps-suffix", "plan",
     lambda t: ["plan", "builtin:box", "--grasps", write_bytes(t, "g.txt", b"1 2 3"), "--out",
                str(t / "plan")], r"g\.txt.*suffix", ("plan",))

_PLAN_TOML = 'name = "plan"\nobjects = ["box"]\ngrasps_per_object = 1\nworkers = 1\n'
_PLAN_CONFIGS = {
    "rolls-zero": ("[plan]\nrolls = 0\n", r"plan\.rolls.*got 0"),
    "rolls-text": ('[plan]\nrolls = "four"\n', r"plan\.rolls.*integer"),
    "grasps-number": ("[plan]\ngrasps = 5\n", r"plan\.grasps.*string"),
    "grasps-missing": ('[plan]\ngrasps = "nosuch.h5"\n', r"nosuch\.h5.*no such file"),
    "grasps-two-objects": ('[plan]\ngrasps = "g.json"\n', r"plan\.grasps.*one object"),
    "grasps-garbage": ('[plan]\ngrasps = "g.h5"\n', r"g\.h5.*HDF5"),
}
for _name, (_text, _match) in _PLAN_CONFIGS.items():
    def _build(t, name=_name, text=_text):
        head = _PLAN_TOML
        if name == "grasps-two-objects":
            grasp_json(t, GOOD_POSES, "g.json")
            head = head.replace('["box"]', '["box", "tall_cylinder"]')
        if name == "grasps-garbage":
            write_bytes(t, "g.h5", GARBAGE)
        return ["run", toml(t, head + text, base=False), "--out-dir", str(t / "run")]
    case(f"run-config-plan-{_name}", "run", _build, _match, ("run",))


# Output paths: unwritable folder, a folder where a file goes, a file where a folder goes.
def _output_cases():
    file_commands = {
        "mesh": lambda o: ["mesh", "box", "-o", o],
        "sample": lambda o: ["sample", "box", "-o", o, "-n", "2", "--seed", "0"],
        "squeeze": lambda o: ["squeeze", *_CYL, "--out", o, "--no-progress"],
        "shake": lambda o: ["shake", *_CYL, "--out", o, "--no-progress", "--workers", "1"],
    }
    suffix = {"mesh": ".msh", "sample": ".h5", "squeeze": ".h5", "shake": ".h5"}
    for command, argv in file_commands.items():
        name = f"out{suffix[command]}"
        case(f"{command}-output-unwritable", command,
             lambda t, a=argv, n=name: a(str(unwritable(t / "ro") / n)),
             r"ro.*(cannot write|permitted|permission)", ("ro/" + name,))
        case(f"{command}-output-is-folder", command,
             lambda t, a=argv, n=name: a(str(_mkdir(t / n))), r"is a folder")
        case(f"{command}-output-parent-is-file", command,
             lambda t, a=argv, n=name: a(str(Path(write_bytes(t, "afile", b"x")) / n)),
             r"afile.*is a file", ("afile/" + name,))
    dir_commands = {
        "plan": lambda o: ["plan", "box", "--out", o, "--candidates", "2", "--no-progress"],
        "run": lambda o: ["run", "ci_small", "--out-dir", o, "--no-progress"],
        "demo": lambda o: ["demo", "--out", o, "--no-progress"],
    }
    for command, argv in dir_commands.items():
        case(f"{command}-output-unwritable", command,
             lambda t, a=argv: a(str(unwritable(t / "ro") / "out")),
             r"ro.*(cannot write|permitted|permission)", ("ro/out",))
        case(f"{command}-output-is-file", command,
             lambda t, a=argv: a(write_bytes(t, "out", b"x")), r"out.*is a file")
        case(f"{command}-output-parent-is-file", command,
             lambda t, a=argv: a(str(Path(write_bytes(t, "afile", b"x")) / "out")),
             r"afile.*is a file", ("afile/out",))
    case("report-run-dir-unwritable", "report",
         lambda t: ["report", str(_readonly_run(t))],
         r"run.*(cannot|permitted|permission)", ("run/report.html", "run/figures"))


def _readonly_run(t: Path) -> Path:
    folder = run_dir(t)
    shutil.rmtree(folder / "figures", ignore_errors=True)
    (folder / "report.html").unlink(missing_ok=True)
    unwritable(folder)
    return folder


_output_cases()


# Damaged run directories (report, report --partial, run resuming).
def _damaged(kind: str):
    def build(t: Path) -> Path:
        folder = run_dir(t)
        if kind == "no-analysis":
            (folder / "analysis.json").unlink()
        elif kind == "cut-results":
            cut(str(folder / "results.csv"), 0.6)
        elif kind == "empty-results":
            (folder / "results.csv").write_bytes(b"")
        elif kind == "header-only-results":
            text = (folder / "results.csv").read_text()
            (folder / "results.csv").write_text(text.splitlines()[0] + "\n")
        elif kind == "rows-missing":
            lines = (folder / "results.csv").read_text().splitlines(keepends=True)
            (folder / "results.csv").write_text("".join(lines[:3]))
        elif kind == "garbage-analysis":
            (folder / "analysis.json").write_bytes(GARBAGE)
        elif kind == "analysis-wrong-shape":
            (folder / "analysis.json").write_text('{"experiment": "monotonicity"}')
        elif kind == "garbage-config":
            (folder / "config.json").write_text("{not json")
        elif kind == "config-bad-value":
            data = json.loads((folder / "config.json").read_text())
            data["seed"] = -4
            (folder / "config.json").write_text(json.dumps(data))
        elif kind == "garbage-environment":
            (folder / "environment.json").write_bytes(GARBAGE)
        elif kind == "truncated-task":
            cut(str(first_task(folder)), 0.5)
        elif kind == "task-not-object":
            first_task(folder).write_text("[1, 2]")
        elif kind == "tasks-a-file":
            shutil.rmtree(folder / "tasks")
            (folder / "tasks").write_text("x")
        elif kind == "garbage-tasks-list":
            (folder / "tasks.json").write_text("[{]")
        elif kind == "no-results":
            (folder / "results.csv").unlink()
        else:
            raise AssertionError(kind)
        return folder
    return build


_DAMAGED = {
    ("report", "no-analysis"): r"analysis\.json.*--reanalyse",
    ("report", "cut-results"): r"results\.csv.*(cut short|cells)",
    ("report", "empty-results"): r"results\.csv.*empty",
    ("report", "header-only-results"): r"results\.csv.*no rows",
    ("report", "rows-missing"): r"results\.csv.*rows but the run has",
    ("report", "garbage-analysis"): r"analysis\.json",
    ("report", "analysis-wrong-shape"): r"analysis\.json.*damaged",
    ("report", "garbage-config"): r"config\.json.*damaged",
    ("report", "config-bad-value"): r"config\.json.*seed",
    ("report", "garbage-environment"): r"environment\.json",
    ("report", "no-results"): r"no results\.csv",
    ("report-partial", "truncated-task"): r"tasks/.*\.json.*damaged",
    ("report-partial", "task-not-object"): r"tasks/.*\.json.*damaged",
    ("report-partial", "tasks-a-file"): r"tasks is a file",
    ("report-partial", "garbage-tasks-list"): r"tasks\.json.*damaged",
    ("report-partial", "garbage-config"): r"config\.json.*damaged",
    ("run", "truncated-task"): r"tasks/.*\.json.*damaged.*delete",
    ("run", "garbage-config"): r"config\.json.*damaged.*restore",
    ("run", "tasks-a-file"): r"tasks is a file",
}
for (_command, _kind), _match in _DAMAGED.items():
    def _build(t, command=_command, kind=_kind):
        folder = _damaged(kind)(t)
        if command == "report":
            return ["report", str(folder)]
        if command == "report-partial":
            return ["report", str(folder), "--partial"]
        path = t / "resume.toml"
        config = json.loads((_TEMPLATE["run"] / "config.json").read_text())
        path.write_text(_toml_of(config))
        return ["run", str(path), "--out-dir", str(folder), "--no-progress"]
    case(f"{_command}-{_kind}", "report" if _command.startswith("report") else "run", _build,
         _match, ("run/report.html",))
case("report-grasp-nosuch", "report", lambda t: ["report", str(run_dir(t)), "--grasp", "nosuch"],
     r"no grasp 'nosuch'", ("run/report.html",))
case("report-no-such-dir", "report", lambda t: ["report", str(t / "nosuch")],
     r"nosuch.*no such run directory", ("nosuch",))
case("report-a-file", "report", lambda t: ["report", write_bytes(t, "afile", b"x")],
     r"afile.*is a file")
case("report-partial-empty-dir", "report", lambda t: ["report", str(_mkdir(t / "empty")),
                                                      "--partial"],
     r"empty.*not a run directory")
case("run-different-configuration", "run",
     lambda t: ["run", toml(t, ""), "--out-dir", str(run_dir(t)), "--no-progress"],
     r"holds \d+ successful grasps of a different configuration", ("run/report.html",))


def _toml_of(config: dict) -> str:
    from softgrasp.experiments.config import config_from_dict, config_toml

    return config_toml(config_from_dict(config))


# ------------------------------------------------------------------------------- running

@contextlib.contextmanager
def guard(simulate: str | None) -> Iterator[None]:
    """Replace the simulator: raise :class:`ReachedSimulation`, or diverge every squeeze."""
    import softgrasp.experiments.evaluate as evaluate
    import softgrasp.sim.protocols as protocols
    from softgrasp.errors import SolverDivergedError

    def reached(*args, **kwargs):
        if simulate == "diverge":
            raise SolverDivergedError("guard: no equilibrium", step=0, residual=1.0,
                                      iterations=1)
        raise ReachedSimulation("the simulation started")

    saved = (evaluate.default_simulate, protocols.ProtocolSqueeze.run)
    evaluate.default_simulate = reached
    protocols.ProtocolSqueeze.run = reached
    try:
        yield
    finally:
        evaluate.default_simulate, protocols.ProtocolSqueeze.run = saved


PROGRESS_COMMANDS = ("mesh", "squeeze", "shake", "plan", "run", "demo")
"""Commands with a progress bar on stderr: run with ``--no-progress``, so that stderr holds only
what the judge reads (the bar is erased on a terminal, its frames stay in a captured stream)."""

CASE_TIMEOUT_S = 120
"""A case still running after this is stopped and judged a traceback (a hang)."""


class CaseHung(Exception):  # noqa: N818
    """Raised by the alarm in a case that runs too long."""


def _alarm(signum, frame):
    raise CaseHung(f"still running after {CASE_TIMEOUT_S} s")


def run_case(item: Case, folder: Path) -> Outcome:
    """Build and run one case in ``folder`` (the working directory while it runs)."""
    import signal

    from softgrasp.cli import main

    argv = item.build(folder)
    if item.command in PROGRESS_COMMANDS and "--no-progress" not in argv:
        argv.append("--no-progress")
    out, err = io.StringIO(), io.StringIO()
    outcome = Outcome(code=None, stdout="", stderr="")
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_TIMEOUT_S)
    # main()'s logging.basicConfig binds to the stderr of the first case; without handlers it
    # binds to this case's, so warnings logged as lines are judged too
    root = logging.getLogger()
    saved_logging = (root.handlers[:], root.level)
    root.handlers.clear()
    try:
        with guard(item.simulate), contextlib.chdir(folder), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            try:
                outcome.code = main(argv)
            except SystemExit as exit_:
                outcome.code = exit_.code if isinstance(exit_.code, int) else 1
                if outcome.code != 2:  # argparse exits with 2; a library's sys.exit is a crash
                    outcome.error = f"SystemExit({exit_.code!r})"
            except ReachedSimulation:
                outcome.reached = True
            except Exception:  # noqa: BLE001 - the judge reports it
                outcome.error = traceback.format_exc()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        root.handlers[:] = saved_logging[0]
        root.setLevel(saved_logging[1])
        restore_writable()
    outcome.stdout, outcome.stderr = out.getvalue(), err.getvalue()
    return outcome


def judge(item: Case, outcome: Outcome, folder: Path) -> tuple[str, str]:
    """(verdict, reason): ``clear``, ``unclear``, ``traceback``, ``silent`` or ``late``."""
    if outcome.reached:
        return "late", "the simulation started"
    if outcome.error or "Traceback" in outcome.stderr:
        return "traceback", (outcome.error or outcome.stderr).strip().splitlines()[-1]
    if outcome.code == 0:
        return "silent", "exit code 0"
    lines = [line for line in outcome.stderr.splitlines() if line.strip()]
    left = [name for name in item.outputs if os.path.lexists(folder / name)]
    if outcome.code != 2:
        return "unclear", f"exit code {outcome.code}"
    if len(lines) != 1:
        return "unclear", f"{len(lines)} lines on stderr: {lines[:3]}"
    if not lines[0].startswith(f"softgrasp {item.command}: error: "):
        return "unclear", f"not a softgrasp error line: {lines[0][:120]}"
    if left:
        return "unclear", f"left behind: {left}"
    return "clear", lines[0]


def names_the_problem(item: Case, outcome: Outcome) -> bool:
    """Whether the error line matches the case's expectation."""
    return re.search(item.match, outcome.stderr, re.IGNORECASE) is not None


def main() -> int:
    """Print the verdict counts of the corpus for the softgrasp on ``sys.path``."""
    counts: dict[str, int] = {}
    details = "-v" in sys.argv
    import time

    for item in CASES:
        folder = Path(tempfile.mkdtemp(prefix="softgrasp-corpus-case-"))
        start = time.perf_counter()
        try:
            outcome = run_case(item, folder)
            verdict, reason = judge(item, outcome, folder)
            if verdict == "clear" and not names_the_problem(item, outcome):
                reason = f"(message does not match {item.match!r}) {reason}"
        except CaseUnavailable as error:
            verdict, reason = "unavailable", str(error)
        except Exception as error:  # noqa: BLE001 - a broken case, not a verdict on softgrasp
            verdict, reason = "broken-case", f"{type(error).__name__}: {error}"
        finally:
            restore_writable()
            shutil.rmtree(folder, ignore_errors=True)
        counts[verdict] = counts.get(verdict, 0) + 1
        if details:
            print(f"{verdict:10s} {time.perf_counter() - start:6.2f}s {item.name}: "
                  f"{reason[:300]}", flush=True)
    total = sum(counts.values())
    print(f"{total} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
