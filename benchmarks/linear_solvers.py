"""Time one factorisation + solve of the projected elastic Hessian + 1e-6 M for each solver.

Run: ``PYTHONPATH=src python benchmarks/linear_solvers.py [--repeat 7] [--mkl-threads 1 2]``.
Uses the squeeze-like states of ``_meshes.py`` at about 1.3k, 4.7k and 8.6k DOF and prints the
median wall (and CPU) time of ``solver.solve(A, b)`` (which includes the format conversion,
analysis and factorisation) and its ratio to plain ``scipy.sparse.linalg.spsolve``; PARDISO once
per MKL thread count (``pardiso@2`` for two threads).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _meshes import SIZES, box_grid, squeezed

from softgrasp.fem.inertia import lumped_masses, mass_matrix
from softgrasp.fem.linear_solver import (
    available_linear_solvers,
    make_linear_solver,
    set_mkl_threads,
)
from softgrasp.fem.material import Material
from softgrasp.fem.neohookean import ElasticModel


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--mkl-threads", type=int, nargs="+", default=[1],
                        help="MKL thread counts to time PARDISO with")
    args = parser.parse_args(argv)
    names = available_linear_solvers()
    if "pardiso" in names:
        names = [n for n in names if n != "pardiso"] + [f"pardiso@{t}" for t in args.mkl_threads]
    print(f"solvers: {names}")
    print(f"{'mesh':>11} {'DOF':>6} {'solver':>14} {'wall ms':>9} {'cpu ms':>9} "
          f"{'vs spsolve':>10} {'residual':>9}")
    material = Material()
    for label, (cells, size) in SIZES.items():
        mesh = box_grid(cells, size)
        model = ElasticModel(mesh, material)
        _, gradient, hessian = model.energy_gradient_hessian(squeezed(mesh))
        a = (hessian + 1e-6 * mass_matrix(lumped_masses(mesh, material.density))).tocsr()
        # A load-like right-hand side: the elastic force plus gravity (rigid modes excited).
        b = -gradient.ravel() + np.tile([0.0, 0.0, -1e-3], mesh.vertex_count)
        results = {}
        for name in names:
            solver_name, _, threads = name.partition("@")
            set_mkl_threads(int(threads) if threads else 1)
            solver = make_linear_solver(solver_name)
            x = solver.solve(a, b)  # warm-up (imports, MKL/CHOLMOD initialisation)
            wall, cpu = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                x = solver.solve(a, b)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            residual = np.abs(a @ x - b).max() / np.abs(b).max()
            results[name] = (float(np.median(wall)), float(np.median(cpu)), residual)
        base = results.get("scipy-spsolve", (np.nan,))[0]
        for name, (wall, cpu, residual) in results.items():
            print(f"{label:>11} {a.shape[0]:>6} {name:>14} {1e3 * wall:9.1f} {1e3 * cpu:9.1f} "
                  f"{wall / base:10.3f} {residual:9.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
