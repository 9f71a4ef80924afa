"""Wrench: friction cones, cone budgets and grasp wrench spaces (numpy only; ``docs/metrics.md``
docs/metrics.md#budgets)."""

from softgrasp.wrench.cones import (
    DEFAULT_EDGE_COUNT,
    DEFAULT_FRICTION,
    friction_cone_edges,
    tangent_frames,
)
from softgrasp.wrench.gws import (
    BUDGETS,
    DEFAULT_BUDGET,
    REFERENCES,
    Budget,
    PreparedContacts,
    WrenchSpace,
    b1_multiple,
    check_budget,
    check_torque_scale,
    contact_wrenches,
    finger_scales,
    frame_wrench_space,
    prepare_contacts,
    reference_point_of,
)

__all__ = [
    "BUDGETS",
    "DEFAULT_BUDGET",
    "DEFAULT_EDGE_COUNT",
    "DEFAULT_FRICTION",
    "REFERENCES",
    "Budget",
    "PreparedContacts",
    "WrenchSpace",
    "b1_multiple",
    "check_budget",
    "check_torque_scale",
    "contact_wrenches",
    "finger_scales",
    "frame_wrench_space",
    "friction_cone_edges",
    "prepare_contacts",
    "reference_point_of",
    "tangent_frames",
]
