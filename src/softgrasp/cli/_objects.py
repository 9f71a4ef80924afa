"""List the built-in objects: every name each command accepts (``box`` or ``builtin:box``).

The ten catalogue objects come first (the experiments' "all objects"), then the extras
(``cylinder``). With ``--mesh`` each object is also meshed (or read from the cache) at
``--resolution`` and its vertex and tet counts, volume, mass and mesh quality are printed.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from softgrasp.cli._types import positive_float
from softgrasp.constants import DENSITY
from softgrasp.objects.catalogue import RESOLUTIONS, Resolution


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mesh", action="store_true",
                        help="also mesh each object and print counts, volume and quality")
    parser.add_argument("--resolution", default=Resolution.COARSE, choices=RESOLUTIONS,
                        help="resolution used with --mesh")
    parser.add_argument("--density", type=positive_float, default=DENSITY,
                        help="density for the mass column [kg/m^3]")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from softgrasp.errors import InvalidInputError
    from softgrasp.geometry.quality import mesh_quality
    from softgrasp.objects import EXTRA_OBJECTS, builtin_names, load_builtin, object_spec

    if not args.density > 0:
        raise InvalidInputError(f"--density must be > 0 kg/m^3, got {args.density}")
    rows: list[dict[str, Any]] = []
    for name in builtin_names():
        if name in EXTRA_OBJECTS:
            mesh = load_builtin(name)
            description, volume = EXTRA_OBJECTS[name]
            row: dict[str, Any] = {"name": name, "description": description,
                   "extent_mm": [round(e * 1e3, 1) for e in np.ptp(mesh.rest_positions, axis=0)],
                   "analytic_volume_cm3": volume * 1e6, "catalogue": False}
        else:
            spec = object_spec(name)
            row = {"name": name, "description": spec.description,
                   "extent_mm": [round(e * 1e3, 1) for e in spec.extent],
                   "analytic_volume_cm3": (float("nan") if spec.analytic_volume is None
                                           else spec.analytic_volume * 1e6),
                   "catalogue": True}
        if args.mesh:
            mesh = load_builtin(name, args.resolution)
            quality = mesh_quality(mesh)
            row.update(resolution=args.resolution, vertices=mesh.vertex_count,
                       tets=mesh.tet_count, volume_cm3=mesh.volume * 1e6,
                       mass_g=mesh.mass(args.density) * 1e3,
                       min_dihedral_deg=quality.min_dihedral_deg,
                       min_radius_ratio=quality.min_radius_ratio)
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if not args.mesh:
        print(f"{'name':<17} {'extent [mm]':>17}  {'volume [cm^3]':>13}  description")
        for row in rows:
            extent = " x ".join(f"{e:.0f}" for e in row["extent_mm"])
            print(f"{row['name']:<17} {extent:>17}  {row['analytic_volume_cm3']:>13.2f}  "
                  f"{row['description']}")
        return 0
    print(f"{'name':<17} {'verts':>6} {'tets':>6} {'vol[cm^3]':>9} {'analytic':>9} "
          f"{'mass[g]':>8} {'min_dih':>7} {'min_rr':>6}   ({args.resolution}, "
          f"{args.density:g} kg/m^3)")
    for row in rows:
        print(f"{row['name']:<17} {row['vertices']:>6} {row['tets']:>6} "
              f"{row['volume_cm3']:>9.2f} {row['analytic_volume_cm3']:>9.2f} "
              f"{row['mass_g']:>8.1f} {row['min_dihedral_deg']:>7.2f} "
              f"{row['min_radius_ratio']:>6.3f}")
    return 0
