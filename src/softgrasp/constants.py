"""Physical constants and shared defaults, each defined once (the bottom layer: every part of
softgrasp may import this module, it imports nothing of softgrasp).

A value that two layers must agree on lives here, and the layers derive their own names from it
(``fem.inertia.STANDARD_GRAVITY``, ``metrics.STANDARD_GRAVITY``, ``wrench.DEFAULT_FRICTION``,
...), so that changing it cannot leave the simulator and the metrics disagreeing. Units are SI.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["CONE_EDGE_COUNT", "DENSITY", "DIRECTION_COUNT", "FRICTION", "GRAVITY",
           "GRAVITY_VECTOR", "POISSON_RATIO", "SHAKE_MAX_ACCELERATION", "SHAKE_RELATIVE_RESOLUTION",
           "SHAKE_RESOLUTION", "SHAKE_TIME_STEP", "YOUNGS_MODULUS"]

GRAVITY = 9.81
"""|g| [m/s^2], used by the simulator (the object's weight), DefGraspSim's target force F* and
the gravity metric's cap m g alike.

9.81 rather than the standard 9.80665: DefGraspSim (Isaac Gym) simulates with 9.81 and its
target force F* = (1 + log10(E)/10) m g / mu is defined with it, so the ground truth we compare
against used it. Simulation and metric must use the same value: Q_sec is capped at m g, and a
grasp that holds exactly the simulated weight must reach that cap, which a 0.035 % difference
between the two would break."""

GRAVITY_VECTOR: NDArray[np.float64] = np.array([0.0, 0.0, -GRAVITY])
"""Gravitational acceleration in the world / object frame (z up) [m/s^2], shape (3,),
read-only: the vector form of :data:`GRAVITY`."""
GRAVITY_VECTOR.flags.writeable = False

DIRECTION_COUNT = 16
"""Gravity / shake directions: DefGraspSim's 16 Deserno "regular" sphere directions, used by
the shake ground truth and the gravity metric (``docs/ground-truth.md#directions``)."""

FRICTION = 0.8
"""Coulomb friction coefficient mu [-] of the paper's experiments: the simulator's contacts,
the metrics' friction cones and the antipodal sampler's cone test."""

CONE_EDGE_COUNT = 8
"""Edges K of the linearised (polyhedral) friction cone of the metrics."""

SHAKE_MAX_ACCELERATION = 50.0
"""Cap of the shake ground truth [m/s^2] (DefGraspSim's largest level): a direction that holds
there is recorded as censored, its failure level lies above the cap
(``docs/ground-truth.md#censoring``)."""

SHAKE_RESOLUTION = 0.1
"""Smallest width of the final bracket of a shake direction's failure acceleration [m/s^2]
(``docs/ground-truth.md#failure-search``; 0.5 before the canonical ramp)."""

SHAKE_RELATIVE_RESOLUTION = 0.01
"""Width of the final bracket of a shake direction as a fraction of its level [-]: the bracket
is max(SHAKE_RESOLUTION, SHAKE_RELATIVE_RESOLUTION * level)
(``docs/ground-truth.md#failure-search``)."""

SHAKE_TIME_STEP = 2e-3
"""Implicit-Euler time step of the contact-loss criterion's dynamic ramp [s]
(``docs/ground-truth.md#contact-loss``: converged for a loss of contact, 0.8 % from 0.5 ms; an
object that slides far along the pads first leaves them at a level that moves by up to 10 %
with the step)."""

YOUNGS_MODULUS = 2e5
"""Young's modulus E [Pa] of the paper's default soft object."""

POISSON_RATIO = 0.3
"""Poisson ratio nu [-] of the paper's default soft object."""

DENSITY = 1000.0
"""Density rho [kg/m^3] of the paper's default soft object."""
