"""Numerical tolerances shared by the metrics (``docs/metrics.md`` says where each is used)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances of the metric pipeline.

    Attributes:
        lambda_min_abs: Contacts with a normal force at or below this are dropped [N]
            (``docs/metrics.md#inputs``).
        lambda_min_rel: ... or at or below this fraction of the largest normal force.
        normal_min: Normals shorter than this are dropped.
        rank_tol: Relative singular-value threshold of the affine-rank check
            (``docs/metrics.md#epsilon``).
        interior_tol: A facet offset must exceed this (scaled units) for force closure.
        gamma_min: Facets whose section normal is shorter than this are vacuous
            (``docs/metrics.md#hull-path``).
    """

    lambda_min_abs: float = 1e-9
    lambda_min_rel: float = 1e-6
    normal_min: float = 1e-12
    rank_tol: float = 1e-9
    interior_tol: float = 1e-10
    gamma_min: float = 1e-12


DEFAULT_TOLERANCES = Tolerances()
