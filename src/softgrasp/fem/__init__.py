"""Finite elements on tet meshes: Stable Neo-Hookean elasticity, inertia, gravity, linear solves."""

from softgrasp.fem.inertia import (
    STANDARD_GRAVITY,
    EnergyInertia,
    body_acceleration,
    gravity_energy,
    gravity_gradient,
    lumped_masses,
    mass_matrix,
)
from softgrasp.fem.linear_solver import (
    LinearSolveError,
    available_linear_solvers,
    make_linear_solver,
)
from softgrasp.fem.material import Material
from softgrasp.fem.neohookean import ElasticModel, von_mises_stress

__all__ = [
    "STANDARD_GRAVITY",
    "ElasticModel",
    "EnergyInertia",
    "LinearSolveError",
    "Material",
    "available_linear_solvers",
    "body_acceleration",
    "gravity_energy",
    "gravity_gradient",
    "lumped_masses",
    "make_linear_solver",
    "mass_matrix",
    "von_mises_stress",
]
