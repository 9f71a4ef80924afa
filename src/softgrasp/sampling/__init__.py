"""softgrasp.sampling: grasp candidates on an object's surface (seeded, reproducible)."""

from softgrasp.sampling.antipodal import GraspCandidates, sample_antipodal_grasps

__all__ = ["GraspCandidates", "sample_antipodal_grasps"]
