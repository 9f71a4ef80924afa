"""softgrasp.sampling: grasp candidates on an object's surface (seeded, reproducible)."""

from softgrasp.sampling.antipodal import (
    MIN_GRASP_WIDTH,
    CandidateOrder,
    GraspCandidates,
    sample_antipodal_grasps,
)

__all__ = ["MIN_GRASP_WIDTH", "CandidateOrder", "GraspCandidates", "sample_antipodal_grasps"]
