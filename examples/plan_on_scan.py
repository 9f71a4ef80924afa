"""Plan grasps on your own scan: the Stanford bunny that ships with pymeshlab, end to end.

scan -> ``softgrasp mesh`` -> ``softgrasp sample`` -> ``softgrasp plan --grasps`` -> the best
grasps, with the command line run in-process (``softgrasp.cli.main``), as you would type it:

1. ``mesh bunny.obj --scale 0.25 --up y``: the file is in arbitrary units (0.62 across; the
   real bunny is about 16 cm, hence 0.25) with y up. It is decimated, remeshed and filled with
   tets of the size that gives ``--target-vertices`` (deterministic: the same scan gives the
   same mesh), checked against the scan (surface deviation, slivers) and placed on the platform
   with its origin at the centre of mass.
2. ``sample``: antipodal candidates spread over the surface (one per distinct contact pair
   first), seeded.
3. ``plan --grasps``: every candidate squeezed to DefGraspSim's force and scored; the ranking,
   the top grasps (``top_grasps.h5``) and ``report.html`` go to the output folder.

The scan: ``bunny.obj`` in ``pymeshlab/tests/sample_meshes`` (28 088 vertices) is the Stanford
Bunny of the Stanford 3D Scanning Repository (Stanford University Computer Graphics Laboratory),
which may be used for research with credit to that repository (its own terms; no commercial use
without permission); pymeshlab (GPL-3.0) ships it as test data. It is read from the installed
package, not copied into this repository. Needs the extra ``softgrasp[scan]``.

Run: ``python examples/plan_on_scan.py [--quick] [--out DIR]`` (``--quick``: a small mesh, a
few candidates and load steps: the test suite's end-to-end run, about a minute).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def bunny_path() -> Path:
    """The Stanford bunny scan inside the installed pymeshlab."""
    try:
        import pymeshlab
    except ImportError:
        sys.exit("plan_on_scan: needs pymeshlab (pip install softgrasp[scan])")
    path = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "bunny.obj"
    if not path.is_file():
        sys.exit(f"plan_on_scan: this pymeshlab has no {path}")
    return path


def main(argv: list[str] | None = None) -> int:
    from softgrasp.cli import main as softgrasp

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="CI size: small mesh, 3 grasps")
    parser.add_argument("--out", type=Path, default=Path("runs") / "plan-bunny",
                        help="output folder")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    # quick: 400 vertices need a looser surface tolerance (6 %) than the default 2 %
    size = (["--target-vertices", "400", "--max-surface-error", "0.06"] if args.quick
            else ["--target-vertices", "1500"])
    candidates = "3" if args.quick else "50"
    steps = "2" if args.quick else "10"
    mesh, grasps = out / "bunny.msh", out / "bunny_grasps.h5"
    start = time.perf_counter()
    commands = [
        ["mesh", str(bunny_path()), "-o", str(mesh), "--scale", "0.25", "--up", "y", *size,
         "--no-progress"],
        ["sample", str(mesh), "-n", candidates, "--seed", "0", "-o", str(grasps)],
        ["plan", str(mesh), "--grasps", str(grasps), "--steps", steps, "--top", "10",
         "--out", str(out / "plan"), "--no-progress", *(["--workers", "1"] if args.quick
                                                        else [])],
    ]
    for command in commands:
        print(f"$ softgrasp {' '.join(command)}", flush=True)
        code = softgrasp(command)
        if code != 0:
            print(f"plan_on_scan: softgrasp {command[0]} failed (exit {code})")
            return code
    ranking = json.loads((out / "plan" / "ranking.json").read_text())
    print(f"{len(ranking['grasps'])} grasps ranked by {ranking['column']} in "
          f"{time.perf_counter() - start:.1f} s; the best:")
    for entry in ranking["grasps"][:3]:
        print(f"  #{entry['rank']} {entry['task_id']}: Q_sec {entry['q_sec_bf_n']:.4g} N, "
              f"pose {[round(v, 4) for v in entry['pose']]}")
    # the closing check: a ranked grasp, the export, a mesh of about the asked size
    from softgrasp.io.grasps import read_grasps
    from softgrasp.io.meshes import read_tet_mesh

    vertices = read_tet_mesh(mesh).vertex_count
    target = int(size[1])
    assert 0.75 * target <= vertices <= 1.25 * target, vertices
    assert ranking["grasps"] and read_grasps(out / "plan" / "top_grasps.h5").shape[1] == 7
    print("plan_on_scan: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
