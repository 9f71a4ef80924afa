"""Generate the built-in objects at every resolution and print their table.

Usage::

    python scripts/make_objects.py                       # all objects, all resolutions
    python scripts/make_objects.py -r coarse medium      # some resolutions
    python scripts/make_objects.py --out meshes/ --format .tet   # also write the meshes
    python scripts/make_objects.py --calibrate           # search each object's edge lengths

The meshes are deterministic (gmsh, OpenCASCADE kernel, one thread, fixed seed) and go through
:func:`softgrasp.objects.load_object`, so they also fill the object cache. Every mesh must pass
the quality thresholds (min dihedral angle, min radius ratio) and have its analytic volume
within 5 % (coarse) or 2 % (the others); the script exits with 1 when one does not.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

VOLUME_TOLERANCE = {"coarse": 0.05, "medium": 0.02, "fine": 0.02, "timing": 0.02}
"""Relative volume error (inscribed mesh vs analytic solid) enforced per resolution."""


def _table(names, resolutions, out: Path | None, suffix: str) -> int:
    from softgrasp.geometry.quality import mesh_quality
    from softgrasp.io.meshes import write_tet_mesh
    from softgrasp.objects import (
        QUALITY_MIN_DIHEDRAL_DEG,
        QUALITY_MIN_RADIUS_RATIO,
        load_object,
        object_spec,
    )

    header = (f"{'name':<17} {'res':<6} {'verts':>6} {'tets':>6} {'volume_cm3':>10} "
              f"{'analytic':>9} {'err_%':>6} {'mass_g':>7} {'min_dih':>7} {'min_rr':>6} "
              f"{'extent_mm':>17} {'time_s':>6}")
    print(header)
    print("-" * len(header))
    failures = []
    for name in names:
        spec = object_spec(name)
        for resolution in resolutions:
            start = time.perf_counter()
            mesh = load_object(name, resolution)
            elapsed = time.perf_counter() - start
            quality = mesh_quality(mesh)
            error = mesh.volume / spec.analytic_volume - 1.0
            extent = "x".join(f"{e * 1e3:.0f}" for e in quality.extent)
            print(f"{name:<17} {resolution:<6} {mesh.vertex_count:>6} {mesh.tet_count:>6} "
                  f"{mesh.volume * 1e6:>10.2f} {spec.analytic_volume * 1e6:>9.2f} "
                  f"{error * 100:>+6.2f} {mesh.mass(1000.0) * 1e3:>7.1f} "
                  f"{quality.min_dihedral_deg:>7.2f} {quality.min_radius_ratio:>6.3f} "
                  f"{extent:>17} {elapsed:>6.2f}")
            tolerance = VOLUME_TOLERANCE[resolution]
            if tolerance is not None and abs(error) > tolerance:
                failures.append(f"{name} {resolution}: volume error {error:+.2%}")
            if (quality.min_dihedral_deg < QUALITY_MIN_DIHEDRAL_DEG
                    or quality.min_radius_ratio < QUALITY_MIN_RADIUS_RATIO):
                failures.append(f"{name} {resolution}: quality {quality.summary()}")
            if out is not None:
                write_tet_mesh(out / f"{name}_{resolution}{suffix}", mesh)
    print(f"\nquality thresholds: min dihedral >= {QUALITY_MIN_DIHEDRAL_DEG:g} deg, min radius "
          f"ratio >= {QUALITY_MIN_RADIUS_RATIO:g}; mass at 1000 kg/m^3; volumes are of the "
          f"inscribed tet mesh (curved surfaces lose volume ~ (h/R)^2)")
    for failure in failures:
        print(f"FAIL {failure}", file=sys.stderr)
    return 1 if failures else 0


def _calibrate(names, resolutions) -> int:
    from softgrasp.objects import TARGET_VERTICES, object_spec
    from softgrasp.objects._gmsh import mesh_occ_solid

    for name in names:
        spec = object_spec(name)
        found = []
        for resolution in resolutions:
            target = TARGET_VERTICES[resolution]
            h = spec.edge_lengths[resolution]
            best = None
            for _ in range(8):
                count = mesh_occ_solid(spec.build, edge_length=h, name=name).vertex_count
                if best is None or abs(count - target) < abs(best[1] - target):
                    best = (h, count)
                if abs(count / target - 1) < 0.03:
                    break
                h *= (count / target) ** (1 / 2.6)
            found.append(best)
            print(f"{name:<17} {resolution:<6} h = {best[0]:.5f} m -> {best[1]} vertices",
                  flush=True)
        print(f"    {name}: _sizes({', '.join(f'{h:.5f}' for h, _ in found)})")
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        import softgrasp  # noqa: F401
    except ImportError:  # run from a checkout without `pip install -e .`
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from softgrasp.objects import RESOLUTIONS, list_objects

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--objects", nargs="+", default=list(list_objects()),
                        choices=list_objects(), metavar="NAME", help="objects to generate")
    parser.add_argument("-r", "--resolutions", nargs="+", default=list(RESOLUTIONS),
                        choices=RESOLUTIONS, help="resolutions to generate")
    parser.add_argument("--out", type=Path, default=None, help="also write the meshes here")
    parser.add_argument("--format", default=".msh",
                        choices=(".msh", ".vtk", ".vtu", ".mesh", ".node", ".tet"),
                        help="file format of --out")
    parser.add_argument("--calibrate", action="store_true",
                        help="search the edge length of each object and resolution that gives "
                             "the target vertex count, and print it for catalogue.py")
    args = parser.parse_args(argv)
    if args.calibrate:
        return _calibrate(args.objects, args.resolutions)
    return _table(args.objects, args.resolutions, args.out, args.format)


if __name__ == "__main__":
    sys.exit(main())
