"""Time the Stable Neo-Hookean kernel: energy, gradient, gradient + projected Hessian.

Run: ``PYTHONPATH=src python benchmarks/elastic.py [--repeat 15]``. Prints the median wall and CPU
time per call and per tet on squeeze-like states of three structured boxes. On a loaded machine
the CPU time is the better estimate of idle single-core wall time (the kernels are serial).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _meshes import SIZES, box_grid, squeezed

from softgrasp.fem.material import Material
from softgrasp.fem.neohookean import ElasticModel


def _median_time(fun, repeat: int) -> tuple[float, float]:
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fun()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args(argv)
    material = Material()
    print(f"{'mesh':>11} {'tets':>6} {'call':>22} {'wall ms':>9} {'cpu ms':>9} "
          f"{'wall us/tet':>11} {'cpu us/tet':>10}")
    for label, (cells, size) in SIZES.items():
        mesh = box_grid(cells, size)
        t0 = time.perf_counter()
        model = ElasticModel(mesh, material)
        x = squeezed(mesh)
        model.energy_gradient_hessian(x)  # compile / load the numba cache, build the pattern
        setup = time.perf_counter() - t0
        calls = {
            "energy": lambda: model.energy(x),  # noqa: B023
            "energy_gradient": lambda: model.energy_gradient(x),  # noqa: B023
            "g + projected H": lambda: model.energy_gradient_hessian(x),  # noqa: B023
            "g + exact H": lambda: model.energy_gradient_hessian(x, project=False),  # noqa: B023
        }
        for name, fun in calls.items():
            wall, cpu = _median_time(fun, args.repeat)
            print(f"{label:>11} {mesh.tet_count:>6} {name:>22} {1e3 * wall:9.2f} {1e3 * cpu:9.2f} "
                  f"{1e6 * wall / mesh.tet_count:11.2f} {1e6 * cpu / mesh.tet_count:10.2f}")
        projected = model.element_hessians(x, project=False)
        needs = np.linalg.eigvalsh(projected)[:, 0] < -1e-10 * np.abs(projected).max()
        print(f"{label:>11} setup (first call incl. pattern) {1e3 * setup:.0f} ms; "
              f"{100 * needs.mean():.0f} % of tets indefinite")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
