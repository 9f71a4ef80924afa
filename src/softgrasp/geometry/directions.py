"""The 16 Deserno "regular" sphere directions (DefGraspSim's gravity/shake set,
``docs/ground-truth.md#directions``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from softgrasp.constants import DIRECTION_COUNT
from softgrasp.errors import InvalidInputError

DESERNO_16_INRADIUS = math.sqrt((90.0 + 24.0 * math.sqrt(2.0)) / 193.0)
"""Inradius r_K of the hull of the 16 directions, 0.801362587967236 (docs/metrics.md#directions)."""


def deserno_regular_directions(count: int) -> NDArray[np.float64]:
    """Deserno's regular equal-area placement of about ``count`` unit vectors, z = polar axis.

    Order: rings from the north pole down, and within a ring by increasing azimuth from +x,
    as DefGraspSim's ``uniform_sphere.get_uniform_directions_regular``.

    Returns:
        Unit vectors, shape (k, 3); k == count for count == 16.
    """
    if count < 1:
        raise InvalidInputError(f"direction count must be >= 1, got {count}")
    area = 4.0 * math.pi / count
    d = math.sqrt(area)
    ring_count = math.floor(math.pi / d)
    d_theta = math.pi / ring_count
    d_phi = area / d_theta
    points = []
    for m in range(ring_count):
        theta = math.pi * (m + 0.5) / ring_count
        per_ring = math.floor(2.0 * math.pi * math.sin(theta) / d_phi)
        for n in range(per_ring):
            phi = 2.0 * math.pi * n / per_ring
            points.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                           math.cos(theta)))
    return np.asarray(points, dtype=float)


def gravity_directions(count: int = DIRECTION_COUNT) -> NDArray[np.float64]:
    """The gravity / shake directions in the object frame (z up), shape (count, 3).

    For ``count == 16`` this is exactly the table of ``docs/ground-truth.md#directions``
    (DefGraspSim's set, mapped from its y-up world back to z-up). The set is centrally
    symmetric.
    """
    directions = deserno_regular_directions(count)
    if count == 16 and len(directions) != 16:  # pragma: no cover - guards the constants above
        raise AssertionError("Deserno placement did not give 16 points")
    # Exact values for the 16-set, so that the table holds to 1e-15.
    directions[np.abs(directions) < 1e-15] = 0.0
    directions.flags.writeable = False
    return directions
