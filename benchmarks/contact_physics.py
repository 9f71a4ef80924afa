"""Measurements of the contact physics against answers it does not produce itself
(``docs/engine.md#contact-measurements``).

Run: ``PYTHONPATH=src python benchmarks/contact_physics.py [stiff] [dhat] [hertz] [frictionless]
[settle SCAN.msh ...]`` (all but ``settle`` by default).

- ``stiff``: the default squeeze (gravity, platform, friction 0.8, 20 steps to DefGraspSim's F*)
  of the coarse built-in box, top-down, at E = 1e4 .. 1e9 Pa: the commanded total force, the
  grip force (half the total is expected), the closing displacement and the iterations.
- ``dhat``: the same squeeze (4 steps) of a 2 cm sphere with a flat base at its equator, with the
  default d^ and half of it: the largest relative change of the force-displacement curve.
- ``hertz``: a 3 cm sphere (E = 200 kPa, nu = 0.3) squeezed between the pads without friction,
  gravity or platform, meshed finely near the two contacts at four resolutions, against Hertz's
  d = (3 F / (4 E* sqrt(R)))^(2/3) per contact (E* = E / (1 - nu^2), rigid flat pad) at small
  loads (d / R < 1 %), and the Richardson extrapolation of the three finest meshes.
- ``frictionless``: squeezes of unsupported objects without friction: Newton iterations per step.
- ``settle SCAN.msh``: the settle of tet mesh files on the platform: iterations and time.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from softgrasp.fem.material import Material
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.objects import load_object
from softgrasp.objects._gmsh import mesh_occ_solid
from softgrasp.sim import (
    Grasp,
    Gripper,
    ModelSettings,
    ProtocolSqueeze,
    Scene,
    SimModel,
    configure_threads,
    settle,
)

TOP_DOWN = (0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0)


def side_grasp(centre=(0.0, 0.0, 0.0)) -> Grasp:
    """Approach along +y, fingers closing along x, grasp centre at ``centre``."""
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    X[:3, 3] = np.asarray(centre) - 0.10 * X[:3, 2]
    return Grasp(X)


def stiff() -> None:
    mesh = load_object("box", "coarse")
    print(f"stiff: coarse box ({mesh.vertex_count} vertices), top-down, default squeeze")
    print("E [Pa] | F* [N] | grip [N] | grip / (F*/2) - 1 | s [mm] | Newton iterations")
    for modulus in (1e4, 1e6, 1e7, 1e8, 1e9):
        model = SimModel(Scene(mesh, Material(modulus, 0.3, 1000.0), Grasp.from_pose(TOP_DOWN)))
        try:
            squeezed = ProtocolSqueeze().squeeze(model)
        except Exception as error:  # noqa: BLE001 - a measurement: report and go on
            print(f"{modulus:.0e} | failed: {error}")
            continue
        scalars = squeezed.trajectory.scalars
        force, grip = scalars["applied_force_n"][-1], scalars["grip_force_n"][-1]
        print(f"{modulus:.0e} | {force:.4f} | {grip:.4f} | {grip / (force / 2) - 1:+.1e} | "
              f"{scalars['closing_displacement_m'][-1] * 1e3:.4g} | "
              f"{int(scalars['newton_iterations'].sum())}")


def _flat_sphere():
    def build(occ) -> None:
        sphere = occ.addSphere(0, 0, 0, 0.02)
        slab = occ.addBox(-0.04, -0.04, -0.04, 0.08, 0.08, 0.024)
        occ.cut([(3, sphere)], [(3, slab)])
    return mesh_occ_solid(build, edge_length=0.006)


def dhat() -> None:
    mesh = _flat_sphere()
    print(f"dhat: sphere R = 2 cm on a flat base ({mesh.vertex_count} vertices), equator grasp, "
          "4 steps to F*")
    print("E [Pa] | d^ [mm] | kappa [Pa] | s at F* [mm] | max |s(d^/2) / s(d^) - 1|")
    for modulus in (1e4, 1e6, 1e8):
        curves, used = [], None
        for scale in (1.0, 0.5):
            scene = Scene(mesh, Material(modulus, 0.3, 1000.0), side_grasp())
            default = ModelSettings().resolve_contact(
                edge_length=scene.surface_edge_length, youngs_modulus=modulus, density=1000.0,
                volume=mesh.volume)
            used = used or default
            model = SimModel(scene, ModelSettings(dhat=scale * default.dhat))
            curves.append(ProtocolSqueeze(steps=4).squeeze(model).trajectory.scalars[
                "closing_displacement_m"])
        change = np.abs(curves[1] / curves[0] - 1).max()
        print(f"{modulus:.0e} | {used.dhat * 1e3:.3f} | {used.barrier_stiffness:.3g} | "
              f"{curves[0][-1] * 1e3:.5g} | {change:.1e}")


def graded_sphere(radius: float, fine: float, coarse: float, *, zone: float):
    """A sphere tet mesh [m] with edge length ``fine`` within ``zone`` of its poles on the x
    axis (where the pads touch it), growing to ``coarse`` elsewhere (gmsh Distance/Threshold
    fields; one thread, fixed seed)."""
    import gmsh

    from softgrasp.geometry.mesh import TetMesh

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.add("graded-sphere")
        occ = gmsh.model.occ
        occ.addSphere(0, 0, 0, radius)
        poles = [occ.addPoint(radius, 0, 0), occ.addPoint(-radius, 0, 0)]
        occ.synchronize()
        field = gmsh.model.mesh.field
        distance = field.add("Distance")
        field.setNumbers(distance, "PointsList", poles)
        threshold = field.add("Threshold")
        field.setNumber(threshold, "InField", distance)
        field.setNumber(threshold, "SizeMin", fine)
        field.setNumber(threshold, "SizeMax", coarse)
        field.setNumber(threshold, "DistMin", zone)
        field.setNumber(threshold, "DistMax", zone + 4 * coarse)
        field.setAsBackgroundMesh(threshold)
        for option in ("MeshSizeFromCurvature", "MeshSizeExtendFromBoundary",
                       "MeshSizeFromPoints"):
            gmsh.option.setNumber(f"Mesh.{option}", 0)
        gmsh.option.setNumber("Mesh.Optimize", 1)
        gmsh.option.setNumber("Mesh.OptimizeNetgen", 1)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, tet_nodes = gmsh.model.mesh.getElementsByType(4)
    finally:
        gmsh.finalize()
    order = np.empty(int(tags.max()) + 1, dtype=np.int64)
    order[tags.astype(np.int64)] = np.arange(len(tags))
    tets = order[np.asarray(tet_nodes, dtype=np.int64).reshape(-1, 4)]
    return TetMesh.from_unoriented(np.asarray(coords, float).reshape(-1, 3), tets,
                                   drop_unused=True)


def hertz(fine_sizes=(0.0016, 0.0011, 0.0008, 0.00055)) -> None:
    radius, modulus, poisson = 0.03, 2e5, 0.3
    effective = modulus / (1 - poisson ** 2)
    per_finger = np.array([0.05, 0.1, 0.2, 0.4])
    theory = (3 * per_finger / (4 * effective * np.sqrt(radius))) ** (2 / 3)
    contact = np.sqrt(radius * theory)
    print(f"hertz: sphere R = {radius * 1e3:.0f} mm, E = {modulus:.0e} Pa, nu = {poisson}, "
          "frictionless pads, no gravity; mesh refined within 8 mm of the two contacts "
          "(6 mm elsewhere)")
    print("per-finger force [N]: " + ", ".join(f"{f:g}" for f in per_finger))
    print("Hertz d [mm]: " + ", ".join(f"{d * 1e3:.4f}" for d in theory)
          + "  (d / R = " + ", ".join(f"{d / radius:.4f}" for d in theory) + "; contact "
          "radius a = " + ", ".join(f"{a * 1e3:.2f}" for a in contact) + " mm)")
    print("h at the contact [mm] | vertices | s [mm] per force | s / d_Hertz - 1 | "
          "iterations | wall [s]")
    results = []
    for h in fine_sizes:
        mesh = graded_sphere(radius, h, 0.006, zone=0.008)
        # 50 x 20 mm pads (the contact radius stays below 4 mm) tessellated at h, the palm
        # clear of the sphere.
        pads = GripperGeometry(pad_length=0.05, pad_width=0.02, finger_base_z=0.06)
        scene = Scene(mesh, Material(modulus, poisson, 1000.0), Grasp.from_pose(TOP_DOWN),
                      Gripper(pads, pad_edge_length=h), gravity=np.zeros(3), platform=False)
        model = SimModel(scene, ModelSettings(friction=0.0))
        start = time.perf_counter()
        squeezed = ProtocolSqueeze(levels=2 * per_finger).squeeze(model)
        wall = time.perf_counter() - start
        s = squeezed.trajectory.scalars["closing_displacement_m"]
        results.append(s)
        print(f"{h * 1e3:.2f} | {mesh.vertex_count} | "
              + ", ".join(f"{v * 1e3:.4f}" for v in s) + " | "
              + ", ".join(f"{v:+.3f}" for v in s / theory - 1) + " | "
              + ",".join(str(int(i)) for i in squeezed.trajectory.scalars["newton_iterations"])
              + f" | {wall:.1f}", flush=True)
    if len(results) >= 3:
        # Richardson on the three finest meshes (h ratio taken from the edge lengths).
        (a, b, c), (ha, hb, hc) = results[-3:], fine_sizes[-3:]
        with np.errstate(divide="ignore", invalid="ignore"):
            order = np.log(np.abs((a - b) / (b - c))) / np.log(ha / hb)
            limit = c + (c - b) / ((hb / hc) ** order - 1)
        print("observed order: " + ", ".join(f"{p:.2f}" for p in order))
        print("Richardson limit [mm]: " + ", ".join(f"{v * 1e3:.4f}" for v in limit)
              + "  (/ Hertz - 1: " + ", ".join(f"{v:+.3f}" for v in limit / theory - 1) + ")")


def frictionless() -> None:
    from softgrasp.geometry.primitives import box_tet_mesh, cylinder_tet_mesh

    cases = {
        "sphere R 3 cm, h 8 mm": (mesh_occ_solid(lambda occ: occ.addSphere(0, 0, 0, 0.03),
                                                 edge_length=0.008),
                                  Grasp.from_pose(TOP_DOWN), Gripper()),
        "cylinder R 3 cm, side": (cylinder_tet_mesh(0.03, 0.10, edge_length=0.01), side_grasp(),
                                  Gripper()),
        "cube 2 cm, plates": (box_tet_mesh([0.02] * 3, [5, 5, 5]), Grasp.from_pose(TOP_DOWN),
                              Gripper(GripperGeometry(pad_length=0.026, pad_width=0.026,
                                                      pad_thickness=0.002,
                                                      finger_base_z=0.087), 2e-3)),
    }
    print("frictionless: no gravity, no platform, 5 steps to 10 N")
    print("object | vertices | Newton iterations per step | held reaction / F (max)")
    for name, (mesh, grasp, gripper) in cases.items():
        scene = Scene(mesh, Material(), grasp, gripper, gravity=np.zeros(3), platform=False)
        model = SimModel(scene, ModelSettings(friction=0.0))
        try:
            squeezed = ProtocolSqueeze(target_force=10.0, steps=5).squeeze(model)
        except Exception as error:  # noqa: BLE001 - a measurement: report and go on
            print(f"{name} | {mesh.vertex_count} | failed: {error}")
            continue
        scalars = squeezed.trajectory.scalars
        ratio = (scalars["rigid_reaction_n"] / scalars["applied_force_n"]).max()
        print(f"{name} | {mesh.vertex_count} | "
              + ", ".join(str(int(i)) for i in scalars["newton_iterations"]) + f" | {ratio:.3f}")


def settle_scans(paths) -> None:
    from softgrasp.io.meshes import read_tet_mesh

    print("settle: Newton iterations, unbalanced force, wall time")
    for path in paths:
        mesh = read_tet_mesh(path)
        start = time.perf_counter()
        settled = settle(mesh, Material())
        print(f"{path} | {mesh.vertex_count} vertices | {settled.iterations} iterations | "
              f"{settled.residual:.2e} N | {time.perf_counter() - start:.1f} s")


def main(argv: list[str]) -> None:
    configure_threads()
    what = argv or ["stiff", "dhat", "hertz", "frictionless"]
    if "settle" in what:
        index = what.index("settle")
        settle_scans(what[index + 1:])
        what = what[:index]
    for name in what:
        {"stiff": stiff, "dhat": dhat, "hertz": hertz, "frictionless": frictionless}[name]()
        print()


if __name__ == "__main__":
    main(sys.argv[1:])
