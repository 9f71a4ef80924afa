"""Static description of a grasp simulation: the grasp pose, the gripper and the scene.

Frames. Everything is simulated in the **object frame** of the input mesh (z up; DefGraspSim
puts the origin at the centre of mass). A grasp pose ``X_object_grasp`` maps grasp-frame
coordinates (``softgrasp.geometry.gripper``: +z approach, fingers close along x, y lateral) into
the object frame.

Platform. The object rests on an analytic plane z = min z(object) - gap under gravity. By
default the gap is the model's approach gap (``SimModel.platform_height``,
``docs/engine.md#barrier-rule``): just inside the barrier's activation distance d^, where the
barrier pressure is a tenth of the reference pressure, so the support is active from the first
Newton iteration (no free-fall mode) and the rest state needs only a small settling motion.
The platform is only seen by the object: like DefGraspSim's hand/platform collision filter, the
fingers never touch it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidConfigError, InvalidGraspError
from softgrasp.fem.inertia import STANDARD_GRAVITY
from softgrasp.fem.material import Material
from softgrasp.geometry.gripper import FINGER_LEFT, FINGER_RIGHT, GripperGeometry
from softgrasp.geometry.mesh import TetMesh
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.geometry.transforms import apply, check_rigid, matrix_to_pose, pose_to_matrix

__all__ = ["Grasp", "Gripper", "Scene"]

PAD_EDGE_MIN, PAD_EDGE_MAX = 1e-3, 3e-3
"""Range of the default finger tessellation (half the object's median surface edge) [m]."""


@dataclass(frozen=True, eq=False)
class Grasp:
    """A grasp pose on an object.

    Attributes:
        X_object_grasp: Pose of the grasp frame in the object frame, rigid (4, 4) [m].
        grasp_id: Optional index of the grasp in its source file.

    Raises:
        InvalidGraspError: if the transform is not finite and rigid.
    """

    X_object_grasp: NDArray[np.float64]
    grasp_id: int | None = None

    def __post_init__(self) -> None:
        X = np.array(self.X_object_grasp, dtype=float)
        if X.shape != (4, 4) or not np.isfinite(X).all():
            raise InvalidGraspError(
                f"Grasp.X_object_grasp must be a finite (4, 4) rigid transform, got shape "
                f"{X.shape}{'' if X.shape != (4, 4) else ' with NaN/inf entries'}")
        check_rigid(X)
        X.flags.writeable = False
        object.__setattr__(self, "X_object_grasp", X)

    @classmethod
    def from_pose(cls, pose: ArrayLike, *, grasp_id: int | None = None) -> Grasp:
        """Grasp from a DefGraspSim pose row (px, py, pz [m], qw, qx, qy, qz).

        Raises:
            InvalidGraspError: on a wrong length, NaN/inf or a zero quaternion.
        """
        p = np.asarray(pose, dtype=float)
        if p.shape != (7,) or not np.isfinite(p).all():
            raise InvalidGraspError(
                f"a grasp pose must be 7 finite numbers (px py pz qw qx qy qz), got {p.tolist()}")
        if np.linalg.norm(p[3:]) < 1e-9:
            raise InvalidGraspError(f"grasp quaternion must be non-zero, got {p[3:].tolist()}")
        return cls(pose_to_matrix(p), grasp_id=grasp_id)

    @property
    def pose(self) -> NDArray[np.float64]:
        """The pose as a DefGraspSim row (7,): position [m], quaternion w-x-y-z."""
        return matrix_to_pose(self.X_object_grasp)

    @property
    def closing_axis(self) -> NDArray[np.float64]:
        """Closing direction of finger 0 in the object frame, unit (3,)."""
        return self.X_object_grasp[:3, 0].copy()

    @property
    def lateral_axis(self) -> NDArray[np.float64]:
        """Lateral axis of the gripper in the object frame, unit (3,)."""
        return self.X_object_grasp[:3, 1].copy()

    @property
    def approach_axis(self) -> NDArray[np.float64]:
        """Approach direction in the object frame, unit (3,)."""
        return self.X_object_grasp[:3, 2].copy()


@dataclass(frozen=True)
class Gripper:
    """The parallel-jaw gripper: geometry and the tessellation of its rigid finger boxes.

    Attributes:
        geometry: Dimensions in the grasp frame.
        pad_edge_length: Target edge length of the finger-pad tessellation [m]; None chooses
            half the object's median surface edge length, clipped to [1, 3] mm. Area-weighted
            barriers need obstacle meshes at or below the object's resolution
            (``docs/engine.md#contact``).
    """

    geometry: GripperGeometry = field(default_factory=GripperGeometry)
    pad_edge_length: float | None = None

    def __post_init__(self) -> None:
        if self.pad_edge_length is not None and not (np.isfinite(self.pad_edge_length)
                                                     and self.pad_edge_length > 0):
            raise InvalidGraspError(
                f"Gripper.pad_edge_length must be None or > 0 m, got {self.pad_edge_length}")

    def finger_surfaces(self, opening: float, *, edge_length: float
                        ) -> list[tuple[NDArray[np.float64], NDArray[np.int64]]]:
        """Tessellated (vertices (v, 3) [m] grasp frame, faces (f, 3)) of fingers 0 and 1.

        The pad faces (normal to the closing axis x) are gridded at ``edge_length``; the box has
        a single cell across its thickness, so the side faces add no vertices (the pads are
        where the object is touched; fewer collision vertices make every ipctk call cheaper).
        """
        return [_box_surface(*self.geometry.finger_box(finger, opening), edge_length)
                for finger in (FINGER_LEFT, FINGER_RIGHT)]


def _box_surface(lower: NDArray, upper: NDArray, edge_length: float
                 ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Watertight outward surface of a box, one cell along x, ``edge_length`` along y and z."""
    size = upper - lower
    divisions = np.maximum(1, np.ceil(size / edge_length).astype(int))
    divisions[0] = 1
    mesh = box_tet_mesh(size, divisions, center=(upper + lower) / 2)
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    return mesh.rest_positions[ids].copy(), remap[mesh.surface_faces]


def _surface_edge_length(mesh: TetMesh) -> float:
    faces = mesh.surface_faces
    x = mesh.rest_positions
    lengths = np.linalg.norm(x[faces] - x[np.roll(faces, 1, axis=1)], axis=2)
    return float(np.median(lengths))


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything that stays fixed during one grasp simulation.

    Attributes:
        mesh: The object at rest, object frame, z up [m].
        material: Object material.
        grasp: The grasp pose on the object.
        gripper: The gripper.
        gravity: Gravitational acceleration in the object frame [m/s^2], shape (3,).
        platform: Whether the object stands on the platform plane.
        platform_gap: Distance of the platform plane below the object's lowest vertex [m],
            >= 0; None (the default) takes the model's approach gap (see the module docstring).
    """

    mesh: TetMesh
    material: Material = field(default_factory=Material)
    grasp: Grasp = field(default_factory=lambda: Grasp(np.eye(4)))
    gripper: Gripper = field(default_factory=Gripper)
    gravity: NDArray[np.float64] = field(default_factory=lambda: STANDARD_GRAVITY.copy())
    platform: bool = True
    platform_gap: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, TetMesh):
            raise InvalidConfigError(f"Scene.mesh must be a TetMesh, got {type(self.mesh)}")
        if not isinstance(self.material, Material):
            raise InvalidConfigError(f"Scene.material must be a Material, got "
                                     f"{type(self.material)}")
        if not isinstance(self.grasp, Grasp):
            raise InvalidConfigError(f"Scene.grasp must be a Grasp, got {type(self.grasp)}")
        g = np.array(self.gravity, dtype=float)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise InvalidConfigError(f"Scene.gravity must be a finite (3,) vector, got {g!r}")
        g.flags.writeable = False
        object.__setattr__(self, "gravity", g)
        gap = self.platform_gap
        if gap is not None and not (isinstance(gap, int | float) and np.isfinite(gap)
                                    and gap >= 0):
            raise InvalidConfigError(f"Scene.platform_gap must be None or >= 0 m, got {gap!r}")

    def platform_height(self, default_gap: float) -> float:
        """z of the platform plane [m] (object frame): ``platform_gap`` (or ``default_gap``
        [m] when it is None) below the object's lowest vertex."""
        gap = default_gap if self.platform_gap is None else self.platform_gap
        return float(self.mesh.rest_positions[:, 2].min() - gap)

    @cached_property
    def surface_edge_length(self) -> float:
        """The object's median surface edge length h [m] (it sets d^ and the pads)."""
        return _surface_edge_length(self.mesh)

    @cached_property
    def pad_edge_length(self) -> float:
        """Finger tessellation edge length actually used [m]."""
        if self.gripper.pad_edge_length is not None:
            return float(self.gripper.pad_edge_length)
        return float(np.clip(0.5 * self.surface_edge_length, PAD_EDGE_MIN, PAD_EDGE_MAX))

    def finger_surfaces_object(self, opening: float
                               ) -> list[tuple[NDArray[np.float64], NDArray[np.int64]]]:
        """Finger surfaces at pad gap ``opening`` [m], vertices in the object frame."""
        return [(apply(self.grasp.X_object_grasp, v), f)
                for v, f in self.gripper.finger_surfaces(opening,
                                                         edge_length=self.pad_edge_length)]

    def boxes_object(self) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Grasp-frame (lower, upper) corners of the open finger boxes and the palm box."""
        geometry = self.gripper.geometry
        return {"left finger": geometry.finger_box(FINGER_LEFT, geometry.max_opening),
                "right finger": geometry.finger_box(FINGER_RIGHT, geometry.max_opening),
                "palm": geometry.palm_box()}


def points_in_boxes(points_grasp: NDArray[np.float64],
                    boxes: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]]
                    ) -> NDArray[np.bool_]:
    """Which points (n, 3) lie inside each box; shape (box_count, n)."""
    return np.array([np.all((points_grasp >= lo) & (points_grasp <= hi), axis=1)
                     for lo, hi in boxes]).reshape(len(boxes), len(points_grasp))
