"""Grasp quality metrics: epsilon, hull volume, gravity resistance Q, monotonicity.

Definitions, budgets, algorithms and known answers: ``docs/metrics.md``. Imports only
numpy/scipy and the lower layers (wrench, geometry, contacts, errors, tolerances); never the
simulator.
"""

from softgrasp.metrics.epsilon import HullResult, HullStatus, affine_rank, hull_metrics
from softgrasp.metrics.frame import (
    B1_FIELDS,
    INCLUDE_B3_DEFAULT,
    FrameMetrics,
    MetricSeries,
    frame_metrics,
    metrics_at_force,
    trajectory_metrics,
)
from softgrasp.metrics.gravity import (
    STANDARD_GRAVITY,
    GravityResult,
    SectionLP,
    gravity_map,
    gravity_quality,
    polytope_inradius,
    projected_quality,
    rescaled_quality,
)
from softgrasp.metrics.monotonicity import (
    ProtocolP1Result,
    ProtocolP2Object,
    ProtocolP2Result,
    RankCorrelations,
    monotonicity,
    protocol_p1,
    protocol_p2,
    rank_correlations,
)

__all__ = [
    "B1_FIELDS",
    "INCLUDE_B3_DEFAULT",
    "STANDARD_GRAVITY",
    "FrameMetrics",
    "GravityResult",
    "HullResult",
    "HullStatus",
    "MetricSeries",
    "ProtocolP1Result",
    "ProtocolP2Object",
    "ProtocolP2Result",
    "RankCorrelations",
    "SectionLP",
    "affine_rank",
    "frame_metrics",
    "gravity_map",
    "gravity_quality",
    "hull_metrics",
    "metrics_at_force",
    "monotonicity",
    "polytope_inradius",
    "projected_quality",
    "protocol_p1",
    "protocol_p2",
    "rank_correlations",
    "rescaled_quality",
    "trajectory_metrics",
]
