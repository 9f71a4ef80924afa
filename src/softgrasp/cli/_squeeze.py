"""Squeeze a soft object at one grasp pose (quasi-static FEM + IPC) and save the trajectory.

MESH is a tet mesh file (.msh, .vtk, .vtu, .mesh, ...) in its object frame, z up (as written by
``softgrasp mesh``), or a built-in object (``cylinder``, ``box``, ``builtin:box``, ...; see
``softgrasp objects``; the coarse resolution). The gripper closes to first contact, then ramps
the squeeze force to --force in --steps load steps; one line is printed per load step, and at
the end the damage measures at the target force (peak and volume-mean von Mises stress,
deformation with the rigid motion removed, strain energy). "Force" is the total squeeze force
(both fingers together) everywhere in softgrasp; the per-finger quantity is the grip force (half
of it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from softgrasp.cli._mesh import add_unit_args
from softgrasp.cli._types import (
    finite_float,
    load_steps,
    nonnegative_int,
    output_file,
    positive_float,
)
from softgrasp.constants import DENSITY, FRICTION, POISSON_RATIO, YOUNGS_MODULUS

TRAJECTORY_SUFFIXES = (".h5", ".hdf5", ".npz")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", metavar="MESH",
                        help="tet mesh file or built-in object (e.g. cylinder, builtin:box)")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--pose", type=finite_float, nargs=7, metavar=("PX", "PY", "PZ", "QW", "QX",
                                                               "QY", "QZ"),
                       help="grasp pose X_object_grasp: position [m], quaternion w-x-y-z")
    which.add_argument("--grasps", type=Path, metavar="FILE",
                       help="grasp file (HDF5 dataset 'poses' (N, 7), or .json)")
    parser.add_argument("--index", type=nonnegative_int, default=0, metavar="I",
                        help="row of --grasps to simulate")
    parser.add_argument("--force", type=positive_float, default=None, metavar="F",
                        help="target squeeze force [N], the total of both fingers (default: "
                             "DefGraspSim's F* = (1 + log10 E / 10) m g / mu)")
    parser.add_argument("--steps", type=load_steps, default=20, metavar="N",
                        help="force load steps")
    parser.add_argument("--youngs-modulus", type=finite_float, default=YOUNGS_MODULUS, metavar="E",
                        help="Young's modulus [Pa]")
    parser.add_argument("--poisson-ratio", type=finite_float, default=POISSON_RATIO, metavar="NU",
                        help="Poisson ratio")
    parser.add_argument("--density", type=finite_float, default=DENSITY, metavar="RHO",
                        help="density [kg/m^3]")
    parser.add_argument("--friction", type=positive_float, default=FRICTION, metavar="MU",
                        help="friction coefficient")
    parser.add_argument("--allow-disconnected", action="store_true",
                        help="accept a mesh of several separate bodies (else an error)")
    parser.add_argument("--out", type=Path, default=Path("run.h5"),
                        help="trajectory file (.h5 or .npz)")
    add_unit_args(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _read_mesh(name: str, args: argparse.Namespace | None = None):
    """A built-in object (coarse) or a tet mesh file, with --scale and the size check."""
    from softgrasp.cli._sample import read_object

    return read_object(name, resolution="coarse", scale=getattr(args, "scale", 1.0),
                       assume_metres=getattr(args, "assume_metres", False),
                       allow_disconnected=getattr(args, "allow_disconnected", False))


def material_from_args(args: argparse.Namespace):
    """The material of --youngs-modulus, --poisson-ratio and --density.

    Raises:
        InvalidInputError: a value the material refuses, naming the option.
    """
    from softgrasp.errors import InvalidInputError, InvalidMaterialError
    from softgrasp.fem.material import Material

    try:
        return Material(args.youngs_modulus, args.poisson_ratio, args.density)
    except InvalidMaterialError as error:
        text = str(error)
        for field, option in (("youngs_modulus", "--youngs-modulus"),
                              ("poisson_ratio", "--poisson-ratio"), ("density", "--density")):
            text = text.replace(f"Material.{field}", option)
        raise InvalidInputError(text) from None


def check_arguments(args: argparse.Namespace, outputs: tuple[Path, ...]):
    """Everything that can fail before the simulation: material, output files, mesh, grasp.

    Returns (mesh, material, grasp).
    """
    material = material_from_args(args)
    output_file(outputs[0], "--out", TRAJECTORY_SUFFIXES)
    for extra in outputs[1:]:
        output_file(extra, "--out")
    mesh = _read_mesh(args.mesh, args)
    return mesh, material, _grasp(args)


def _grasp(args: argparse.Namespace):
    from softgrasp.errors import InvalidInputError
    from softgrasp.sim import Grasp

    if args.pose is not None:
        return Grasp.from_pose(args.pose)
    from softgrasp.io.grasps import read_grasps

    poses = read_grasps(args.grasps)
    if not 0 <= args.index < len(poses):
        raise InvalidInputError(f"--index {args.index} is outside the {len(poses)} grasps of "
                                f"{args.grasps}")
    return Grasp.from_pose(poses[args.index], grasp_id=args.index)


def run(args: argparse.Namespace) -> int:
    from softgrasp.cli._mesh import warnings_to_log

    with warnings_to_log("squeeze"):   # warnings as log lines, not through the bar
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from softgrasp.sim import ProtocolSqueeze, Scene, Simulator, SolverSettings

    mesh, material, grasp = check_arguments(args, (args.out,))
    settings = SolverSettings(friction=args.friction)
    protocol = ProtocolSqueeze(target_force=args.force, steps=args.steps)
    sim = Simulator(Scene(mesh, material, grasp), settings)
    levels = protocol.force_levels(sim)
    print(f"squeeze {args.mesh}: {mesh.vertex_count} vertices, {mesh.tet_count} tets, "
          f"target {levels[-1]:.3f} N in {len(levels)} steps")
    start = time.perf_counter()
    bar = tqdm(total=len(levels), unit="step", disable=args.no_progress, file=sys.stderr)
    last = [start]

    def report(index: int, result, summary: dict) -> None:
        now = time.perf_counter()
        left, right = summary["contact_counts"]
        closing_mm = summary["closing_displacement_m"] * 1e3
        tqdm.write(f"step {index + 1:3d}/{len(levels)}  force {summary['applied_force_n']:8.3f} N"
                   f"  grip {summary['grip_force_n']:8.3f} N  contacts {left:3d} | {right:3d}"
                   f"  newton {result.iterations:3d}  s {closing_mm:7.3f} mm"
                   f"  time {now - last[0]:6.2f} s")
        last[0] = now
        bar.update(1)

    try:
        trajectory = protocol.run(sim, callback=report)
    finally:
        bar.close()
    path = trajectory.save(args.out)
    print(f"saved {len(trajectory)} frames to {path} ({time.perf_counter() - start:.1f} s)")
    from softgrasp.metrics.damage import trajectory_damage

    damage = trajectory_damage(trajectory, mesh.rest_positions, mesh.tets, len(trajectory) - 1,
                               mesh.rest_volumes)
    print(f"at the target force: peak von Mises stress {damage.peak_von_mises / 1e3:.3g} kPa "
          f"(volume mean {damage.mean_von_mises / 1e3:.3g} kPa), deformation with the rigid "
          f"motion removed {damage.max_deformation * 1e3:.3g} mm max "
          f"({damage.mean_deformation * 1e3:.3g} mm mean), strain energy "
          f"{damage.strain_energy * 1e3:.3g} mJ")
    return 0
