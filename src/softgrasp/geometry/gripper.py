"""Geometry of a Franka-hand-like parallel-jaw gripper, in the grasp frame.

Grasp frame (DefGraspSim / graspsampling convention): origin at the hand origin, **+z is the
approach direction**, the fingers close along **x**, and **y** is the lateral axis (the width of
the pads). Finger 0 ("left") sits on the -x side and closes along +x; finger 1 ("right") sits on
the +x side and closes along -x. The grasp centre (midpoint of the two contacts) is at
``(0, 0, standoff)``: a grasp pose ``X_object_grasp`` places that point on the object.

Default dimensions follow DefGraspSim's fingers (54 mm long, 21 mm wide, 10.2 mm thick, mounted
58.4 mm from the hand origin, tip at 112.4 mm) and the sampler's Panda model (80 mm maximum
opening, 0.10 m fingertip standoff, closing region 80 x 10 x 40 mm centred at z = 0.09 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from softgrasp.errors import InvalidGraspError

FINGER_LEFT, FINGER_RIGHT = 0, 1


@dataclass(frozen=True)
class GripperGeometry:
    """Dimensions of the parallel-jaw gripper [m], all in the grasp frame.

    Attributes:
        max_opening: Largest gap between the two inner pad faces.
        pad_length: Finger extent along the approach axis z.
        pad_width: Finger extent along the lateral axis y.
        pad_thickness: Finger extent along the closing axis x.
        finger_base_z: z of the finger's base (where it joins the palm).
        standoff: z of the grasp centre (the point between the pads that a pose puts on the object).
        palm_size: Palm box extents (x, y, z); the palm spans z in [finger_base_z - palm_size[2],
            finger_base_z].
        closing_region_size: Box (x, y, z) between the fingers that must intersect the object.
        closing_region_center_z: z of that box's centre.
    """

    max_opening: float = 0.08
    pad_length: float = 0.054
    pad_width: float = 0.021
    pad_thickness: float = 0.0102
    finger_base_z: float = 0.0584
    standoff: float = 0.10
    palm_size: tuple[float, float, float] = (0.204, 0.063, 0.0584)
    closing_region_size: tuple[float, float, float] = (0.08, 0.01, 0.04)
    closing_region_center_z: float = 0.09

    def __post_init__(self) -> None:
        for name in ("max_opening", "pad_length", "pad_width", "pad_thickness", "finger_base_z"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidGraspError(f"GripperGeometry.{name} must be > 0 m, got {value}")
        if not self.finger_base_z < self.standoff <= self.tip_z:
            raise InvalidGraspError(
                f"GripperGeometry.standoff = {self.standoff} m must lie on the pads, in "
                f"({self.finger_base_z}, {self.tip_z}]"
            )
        if any(not s > 0 for s in (*self.palm_size, *self.closing_region_size)):
            raise InvalidGraspError("GripperGeometry palm and closing-region sizes must be > 0")

    @property
    def tip_z(self) -> float:
        """z of the fingertips [m]."""
        return self.finger_base_z + self.pad_length

    @property
    def closing_axis(self) -> NDArray[np.float64]:
        """Closing direction of finger 0 in the grasp frame, (1, 0, 0)."""
        return np.array([1.0, 0.0, 0.0])

    @property
    def lateral_axis(self) -> NDArray[np.float64]:
        """Lateral axis of the gripper in the grasp frame, (0, 1, 0)."""
        return np.array([0.0, 1.0, 0.0])

    def finger_box(self, finger: int, opening: float) -> tuple[NDArray[np.float64],
                                                               NDArray[np.float64]]:
        """Lower and upper corners (3,) of one finger's box at a pad gap of ``opening`` [m]."""
        if finger not in (FINGER_LEFT, FINGER_RIGHT):
            raise InvalidGraspError(f"finger must be 0 (left) or 1 (right), got {finger}")
        if not 0 <= opening <= self.max_opening + 1e-12:
            raise InvalidGraspError(
                f"opening {opening} m outside [0, {self.max_opening}] (the maximum opening)"
            )
        half = opening / 2
        x = (-half - self.pad_thickness, -half) if finger == FINGER_LEFT else \
            (half, half + self.pad_thickness)
        y = (-self.pad_width / 2, self.pad_width / 2)
        z = (self.finger_base_z, self.tip_z)
        return np.array([x[0], y[0], z[0]]), np.array([x[1], y[1], z[1]])

    def palm_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper corners (3,) of the palm box."""
        sx, sy, sz = self.palm_size
        return (np.array([-sx / 2, -sy / 2, self.finger_base_z - sz]),
                np.array([sx / 2, sy / 2, self.finger_base_z]))

    def closing_region_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper corners (3,) of the closing region between the pads."""
        size = np.asarray(self.closing_region_size)
        center = np.array([0.0, 0.0, self.closing_region_center_z])
        return center - size / 2, center + size / 2
