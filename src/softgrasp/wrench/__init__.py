"""Wrench: friction cones and grasp wrench spaces (numpy only)."""

from softgrasp.wrench.cones import (
    DEFAULT_EDGE_COUNT,
    DEFAULT_FRICTION,
    friction_cone_edges,
    tangent_frames,
)
from softgrasp.wrench.gws import (
    BUDGETS,
    DEFAULT_BUDGET,
    PRESSURE_SMOOTHING,
    REFERENCES,
    Budget,
    PreparedContacts,
    WrenchSpace,
    b1_multiple,
    check_budget,
    check_torque_scale,
    contact_wrenches,
    frame_wrench_space,
    prepare_contacts,
    pressure_scales,
    reference_point_of,
)

__all__ = [
    "BUDGETS",
    "DEFAULT_BUDGET",
    "DEFAULT_EDGE_COUNT",
    "DEFAULT_FRICTION",
    "PRESSURE_SMOOTHING",
    "REFERENCES",
    "Budget",
    "PreparedContacts",
    "WrenchSpace",
    "b1_multiple",
    "check_budget",
    "check_torque_scale",
    "contact_wrenches",
    "frame_wrench_space",
    "friction_cone_edges",
    "prepare_contacts",
    "pressure_scales",
    "reference_point_of",
    "tangent_frames",
]
