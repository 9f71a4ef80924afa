"""Antipodal grasp candidates on a tet mesh's surface (DefGraspSim's sampler, made reproducible).

The algorithm follows graspsampling's ``AntipodalSampler`` (docs/scans.md#candidates):

1. Draw a surface point ``p0`` (area-weighted) and its outward face normal ``n0``.
2. Cast a ray from ``p0`` along ``-n0`` (trimesh ray casting); the first surface hit beyond
   ``p0`` is where the ray leaves the object: the opposite contact ``p1`` with normal ``n1``.
   graspsampling takes the *last* hit returned; the first exit is the one whose segment lies
   inside the object, which is what a pinch needs on non-convex shapes (a ring's tube).
3. Keep the pair if ``min_width <= |p1 - p0| <= max_opening`` and both contacts lie in the
   friction cone of half-angle ``atan(friction)`` about the contact axis (``n0`` is exactly
   antiparallel to the axis; ``n1`` is checked).
4. Make ``roll_count`` poses rolled about the contact axis, evenly spaced over a full turn and
   starting from the most top-down approach (+z of the grasp frame closest to the object's -z),
   so that flat objects lying on the platform get their one feasible roll. The grasp frame's x
   axis points from ``p0`` (finger 0, the -x finger) to ``p1`` (finger 1), the grasp centre
   ``(0, 0, standoff)`` is the contacts' midpoint, and +z is the approach direction. The rolls
   of a pair are checked lazily, in that order, when the pair is used.
5. Reject poses where the palm or a finger box (at full opening) overlaps the object surface
   or reaches below the platform (the plane ``z = min z`` of the object), or where the closing
   region misses the object. Box-triangle overlap is an exact separating-axis test.

6. Order the candidates (:class:`CandidateOrder`). ``PAIRS_FIRST`` (the default) spreads them
   over the object: a pair whose grasp centre lies within ``separation`` (10 % of the object's
   size) of an accepted pair's, with an axis within 30 degrees, is the same place and waits in
   reserve; the first ``count`` places get one pose each (their first collision-free roll), then
   reserve pairs, then further rolls. ``ROLLS_FIRST`` is DefGraspSim's order, every roll of a
   pair before the next pair; the paper experiments keep it.

Reproducibility: every attempt (one surface point) draws from its own stream,
``SeedSequence(seed).spawn(...)``, in order, and the same seed gives the same candidates. Asking
for more candidates never changes the earlier ones as long as the first request found its
``count`` places (``PAIRS_FIRST``) or grasps (``ROLLS_FIRST``) before running out of attempts.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from softgrasp._arrays import readonly
from softgrasp.constants import FRICTION
from softgrasp.errors import InvalidGraspError, InvalidInputError, SoftGraspWarning
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.mesh import TetMesh
from softgrasp.geometry.transforms import matrix_to_pose

_BATCH = 64  # attempts per ray-casting batch
_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class GraspCandidates:
    """Collision-free antipodal grasp candidates, in the object frame.

    Attributes:
        poses: DefGraspSim pose rows [px, py, pz, qw, qx, qy, qz] [m], shape (N, 7).
        X_object_grasp: The same poses as rigid transforms, shape (N, 4, 4).
        contact_points: Contacts of finger 0 (-x side) and finger 1 [m], shape (N, 2, 3).
        contact_normals: Outward unit surface normals at those contacts, shape (N, 2, 3).
        widths: Distance between the two contacts [m], shape (N,).
        roll_angles: Roll about the contact axis [rad] from the top-down approach, (N,).
        attempt_ids: Index of the surface-point attempt (random stream) of each grasp, (N,).
        seed_entropy: Entropy of the root ``SeedSequence`` (record it to reproduce the run).
        attempts: Surface points drawn.
        rejections: Counts of rejected pairs or poses by reason (``no_hit``, ``width``,
            ``friction``, ``collision``, ``platform``, ``closing_region``).
    """

    poses: NDArray[np.float64]
    X_object_grasp: NDArray[np.float64]
    contact_points: NDArray[np.float64]
    contact_normals: NDArray[np.float64]
    widths: NDArray[np.float64]
    roll_angles: NDArray[np.float64]
    attempt_ids: NDArray[np.int64]
    seed_entropy: int
    attempts: int
    rejections: Mapping[str, int]

    def __post_init__(self) -> None:
        n = len(self.poses)
        shapes = {"poses": (n, 7), "X_object_grasp": (n, 4, 4), "contact_points": (n, 2, 3),
                  "contact_normals": (n, 2, 3), "widths": (n,), "roll_angles": (n,),
                  "attempt_ids": (n,)}
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name))
            if value.shape != shape:
                raise InvalidGraspError(f"GraspCandidates.{name} must have shape {shape}, got "
                                        f"{value.shape}")
            dtype = np.int64 if name == "attempt_ids" else np.float64
            object.__setattr__(self, name, readonly(value, dtype))
        object.__setattr__(self, "rejections", MappingProxyType(dict(self.rejections)))

    def __len__(self) -> int:
        return len(self.poses)


def _triangles_overlap_box(triangles: NDArray, lower: NDArray, upper: NDArray) -> bool:
    """Whether any triangle (T, 3, 3) overlaps the axis-aligned box (separating-axis test)."""
    center, half = (lower + upper) / 2, (upper - lower) / 2
    v = triangles - center
    near = ~((v.min(axis=1) > half).any(axis=1) | (v.max(axis=1) < -half).any(axis=1))
    v = v[near]
    if len(v) == 0:
        return False
    edges = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]], axis=1)
    cross_axes = np.cross(np.eye(3)[None, :, None, :], edges[:, None, :, :]).reshape(-1, 9, 3)
    normal = np.cross(edges[:, 0], edges[:, 1])[:, None, :]
    axes = np.concatenate([cross_axes, normal], axis=1)                   # (T, 10, 3)
    projections = np.einsum("tad,tkd->tak", axes, v)                      # (T, 10, 3)
    radius = np.abs(axes) @ half                                          # (T, 10)
    separated = (projections.min(axis=2) > radius) | (projections.max(axis=2) < -radius)
    return bool((~separated.any(axis=1)).any())


def _box_corners(lower: NDArray, upper: NDArray) -> NDArray:
    pick = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    return np.where(pick == 0, lower, upper)


def _perpendicular(axis: NDArray) -> NDArray:
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    return u / np.linalg.norm(u)


def _root_seed(rng: np.random.Generator | int | None) -> np.random.SeedSequence:
    if isinstance(rng, np.random.Generator):
        return np.random.SeedSequence(int(rng.integers(0, 2**63)))
    if rng is None or isinstance(rng, (int, np.integer)):
        if rng is not None and int(rng) < 0:
            raise InvalidInputError(f"rng seed must be >= 0, got {rng}")
        return np.random.SeedSequence(None if rng is None else int(rng))
    raise InvalidInputError(f"rng must be a numpy Generator, an int seed or None, got "
                            f"{type(rng).__name__}")


class CandidateOrder(StrEnum):
    """In which order candidates are taken from the contact pairs found."""

    PAIRS_FIRST = "pairs_first"
    """One pose per distinct contact pair (spread over the surface), then near-duplicate pairs,
    then further rolls of the pairs: ``count`` candidates cover ``count`` places."""
    ROLLS_FIRST = "rolls_first"
    """DefGraspSim's order: every feasible roll of a pair before the next pair (``count`` = 10
    with 4 rolls covers about 3 places). The paper experiments keep it."""


PLAN_CLEARANCE = 1e-3
"""Clearance [m] of ``plan``'s candidates (``clearance``): more than the contact layer d^ of
meshes with edges up to 2 cm (d^ = 0.05 h), so that no open finger's side starts inside it."""

MIN_GRASP_WIDTH = 0.01
"""Default narrowest contact pair [m]: a pinch on a feature thinner than 1 cm (the bunny's 8-11 mm
ears, a rim) has one or two coarse FEM elements across it and scored Q = 0 on 7 of 10 bunny
candidates; such pairs are rejected (``min_width``, ``--min-width``)."""
PAIR_SEPARATION_FRACTION = 0.1
"""Two contact pairs are the same place when their grasp centres are closer than this fraction of
the object's size (largest bounding-box side) and their contact axes are within
:data:`PAIR_AXIS_TOLERANCE_DEG`."""
PAIR_AXIS_TOLERANCE_DEG = 30.0
"""Axis tolerance of that comparison [deg]."""


class _Pair:
    """A contact pair that passed the width and friction tests; its rolls are checked lazily."""

    def __init__(self, attempt: int, p0, p1, n0, n1, width: float, roll_count: int):
        self.attempt, self.points, self.normals, self.width = attempt, (p0, p1), (n0, n1), width
        self.center = (p0 + p1) / 2
        self.axis = (p1 - p0) / width
        self.next_roll = 0
        self.roll_count = roll_count


def sample_antipodal_grasps(mesh: TetMesh, *, count: int = 50,
                            gripper: GripperGeometry | None = None, friction: float = FRICTION,
                            roll_count: int = 4, min_width: float = MIN_GRASP_WIDTH,
                            order: CandidateOrder | str = CandidateOrder.PAIRS_FIRST,
                            separation: float | None = None, max_attempts: int | None = None,
                            clearance: float = 0.0,
                            rng: np.random.Generator | int | None = None) -> GraspCandidates:
    """Sample collision-free antipodal grasps on ``mesh``'s surface (see the module docstring).

    Args:
        mesh: Object in its frame (z up; the platform is the plane at its lowest vertex).
        count: Wanted number of grasps (>= 1).
        gripper: Gripper geometry; the default Franka-like hand when None.
        friction: Friction coefficient mu (> 0) of the antipodal test.
        roll_count: Rolls about the contact axis per contact pair (>= 1); DefGraspSim's
            configuration uses 6, DefGraspNets 4.
        min_width: Contact pairs closer than this [m] are dropped (:data:`MIN_GRASP_WIDTH`);
            pairs wider than the gripper's opening always are.
        order: :class:`CandidateOrder` (spread over the surface first, or DefGraspSim's).
        separation: Centre distance [m] under which two pairs (with axes within
            :data:`PAIR_AXIS_TOLERANCE_DEG`) are one place; :data:`PAIR_SEPARATION_FRACTION` of
            the object's size when None. Only used with ``PAIRS_FIRST``.
        clearance: Gap [m] the open gripper's palm and fingers must keep from the object (the
            collision boxes are grown by it). 0 (the paper experiments) allows a finger's side
            to graze the object; ``plan`` asks for :data:`PLAN_CLEARANCE`, since a finger side
            within the contact layer of the object cannot close onto it.
        max_attempts: Surface points drawn at most; ``100 * count`` when None.
        rng: Generator, seed or None (fresh entropy, recorded in ``seed_entropy``).

    Returns:
        Up to ``count`` candidates.

    Raises:
        InvalidInputError: bad options.
        InvalidGraspError: not a single valid grasp within ``max_attempts`` (the message gives
            the rejection counts, e.g. every pair wider than the opening).

    Warns:
        SoftGraspWarning: fewer than ``count`` grasps were found.
    """
    import trimesh

    gripper = GripperGeometry() if gripper is None else gripper
    if not (isinstance(count, (int, np.integer)) and count >= 1):
        raise InvalidInputError(f"count must be an integer >= 1, got {count}")
    if not (np.isfinite(friction) and friction > 0):
        raise InvalidInputError(f"friction must be > 0, got {friction}")
    if not (isinstance(roll_count, (int, np.integer)) and roll_count >= 1):
        raise InvalidInputError(f"roll_count must be an integer >= 1, got {roll_count}")
    if not 0 <= min_width < gripper.max_opening:
        raise InvalidInputError(f"min_width must be in [0, {gripper.max_opening}) m, got "
                                f"{min_width}")
    try:
        order = CandidateOrder(order)
    except ValueError:
        raise InvalidInputError(f"order must be one of {[o.value for o in CandidateOrder]}, got "
                                f"{order!r}") from None
    max_attempts = 100 * int(count) if max_attempts is None else int(max_attempts)
    if max_attempts < 1:
        raise InvalidInputError(f"max_attempts must be >= 1, got {max_attempts}")
    root = _root_seed(rng)

    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    vertices = mesh.rest_positions[ids]
    faces = remap[mesh.surface_faces]
    triangles = vertices[faces]                                            # (F, 3, 3)
    face_normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    areas = np.linalg.norm(face_normals, axis=1)
    face_normals = face_normals / areas[:, None]
    cumulative = np.cumsum(areas) / areas.sum()
    platform_z = float(vertices[:, 2].min())
    scale = float(np.ptp(vertices, axis=0).max())
    if separation is None:
        separation = PAIR_SEPARATION_FRACTION * scale
    if not (np.isfinite(separation) and separation >= 0):
        raise InvalidInputError(f"separation must be >= 0 m, got {separation}")
    surface = trimesh.Trimesh(vertices, faces, process=False)

    cos_cone = math.cos(math.atan(friction))
    cos_axis = math.cos(math.radians(PAIR_AXIS_TOLERANCE_DEG))
    if not (math.isfinite(clearance) and 0 <= clearance < gripper.max_opening / 2):
        raise InvalidInputError(f"clearance must be in [0, {gripper.max_opening / 2}) m, got "
                                f"{clearance}")
    boxes = [gripper.palm_box(), gripper.finger_box(0, gripper.max_opening),
             gripper.finger_box(1, gripper.max_opening)]
    grown = [(lo - clearance, hi + clearance) for lo, hi in boxes]
    box_corners = np.concatenate([_box_corners(lo, hi) for lo, hi in boxes])   # (24, 3)
    box_centers = np.array([(lo + hi) / 2 for lo, hi in boxes])                   # (3, 3)
    closing_lower, closing_upper = gripper.closing_region_box()
    rejections = dict.fromkeys(("no_hit", "width", "friction", "collision", "platform",
                                "closing_region"), 0)

    def pairs():
        """Contact pairs passing the width and friction tests, in attempt order."""
        attempts = 0
        while attempts < max_attempts:
            batch = min(_BATCH, max_attempts - attempts)
            streams = [np.random.default_rng(child) for child in root.spawn(batch)]
            draws = np.array([stream.random(3) for stream in streams])     # (batch, 3)
            face_ids = np.minimum(np.searchsorted(cumulative, draws[:, 0], side="right"),
                                  len(faces) - 1)
            s, t = np.sqrt(draws[:, 1]), draws[:, 2]
            weights = np.stack([1 - s, s * (1 - t), s * t], axis=1)
            points = np.einsum("bk,bkd->bd", weights, triangles[face_ids])
            normals = face_normals[face_ids]
            directions = -normals
            origins = points + directions * (1e-9 * scale)
            hit_points, ray_ids, tri_ids = surface.ray.intersects_location(
                origins, directions, multiple_hits=True)
            distance = np.einsum("hd,hd->h", hit_points - points[ray_ids], directions[ray_ids])
            valid = (distance > 1e-7 * scale) & (tri_ids != face_ids[ray_ids])
            first = np.full(batch, np.inf)
            first_tri = np.full(batch, -1)
            first_point = np.zeros((batch, 3))
            for h in np.flatnonzero(valid):  # nearest valid hit per ray (few hits per ray)
                r = ray_ids[h]
                if distance[h] < first[r]:
                    first[r], first_tri[r], first_point[r] = distance[h], tri_ids[h], hit_points[h]
            for b in range(batch):
                attempt = attempts + b
                yield attempt, None   # one surface point drawn
                if first_tri[b] < 0:
                    rejections["no_hit"] += 1
                    continue
                width = float(first[b])
                if not min_width <= width <= gripper.max_opening:
                    rejections["width"] += 1
                    continue
                p0, p1, n0, n1 = points[b], first_point[b], normals[b], face_normals[first_tri[b]]
                axis = (p1 - p0) / width
                if float(n1 @ axis) < cos_cone or float(-n0 @ axis) < cos_cone:
                    rejections["friction"] += 1
                    continue
                yield attempt, _Pair(attempt, p0, p1, n0, n1, width, roll_count)
            attempts += batch

    def next_feasible(pair: _Pair):
        """The pair's next collision-free roll (X, roll angle), or None when none is left."""
        down = _DOWN - pair.axis * (pair.axis @ _DOWN)   # -z projected off the axis: top-down
        down_norm = float(np.linalg.norm(down))
        u = down / down_norm if down_norm > 1e-9 else _perpendicular(pair.axis)
        v = np.cross(pair.axis, u)
        while pair.next_roll < pair.roll_count:
            k = pair.next_roll
            pair.next_roll += 1
            roll = 2 * math.pi * k / pair.roll_count   # 0: the top-down approach u
            z = math.cos(roll) * u + math.sin(roll) * v
            R = np.column_stack([pair.axis, np.cross(z, pair.axis), z])
            origin = pair.center - gripper.standoff * z
            if (box_corners @ R[2] + origin[2]).min() < platform_z:
                rejections["platform"] += 1
                continue
            local = (triangles - origin) @ R                                # grasp frame
            if any(_triangles_overlap_box(local, lo, hi) for lo, hi in grown):
                rejections["collision"] += 1
                continue
            if not _triangles_overlap_box(local, closing_lower, closing_upper):
                rejections["closing_region"] += 1
                continue
            # A box that touches no triangle may still lie wholly inside the object.
            if surface.contains(box_centers @ R.T + origin).any():
                rejections["collision"] += 1
                continue
            X = np.eye(4)
            X[:3, :3], X[:3, 3] = R, origin
            return X, roll
        return None

    accepted: list[tuple] = []

    def take(pair: _Pair, found) -> None:
        X, roll = found
        accepted.append((X, pair.points, pair.normals, pair.width, roll, pair.attempt))

    attempts = 0
    if order is CandidateOrder.ROLLS_FIRST:
        for attempt, pair in pairs():
            attempts = attempt + 1
            while pair is not None and len(accepted) < count:
                found = next_feasible(pair)
                if found is None:
                    break
                take(pair, found)
            if len(accepted) == count:
                break
    else:
        distinct: list[_Pair] = []
        reserve: list[_Pair] = []
        for attempt, pair in pairs():
            attempts = attempt + 1
            if pair is None:
                continue
            if any(np.linalg.norm(pair.center - d.center) < separation
                   and abs(float(pair.axis @ d.axis)) >= cos_axis for d in distinct):
                reserve.append(pair)   # checked for collisions only if it is needed
                continue
            found = next_feasible(pair)
            if found is None:
                continue
            take(pair, found)
            distinct.append(pair)
            if len(distinct) == count:
                break
        for pair in reserve:                        # then near-duplicate places
            if len(accepted) == count:
                break
            found = next_feasible(pair)
            if found is not None:
                take(pair, found)
                distinct.append(pair)
        while len(accepted) < count:                # then more rolls, round-robin over places
            added = False
            for pair in distinct:
                if len(accepted) == count:
                    break
                found = next_feasible(pair)
                if found is not None:
                    take(pair, found)
                    added = True
            if not added:
                break
    if not accepted:
        raise InvalidGraspError(
            f"no collision-free antipodal grasp in {attempts} attempts (rejections: "
            f"{', '.join(f'{k} {v}' for k, v in rejections.items())}); is the object wider "
            f"than the {gripper.max_opening * 1e3:.0f} mm opening everywhere, or in millimetres "
            f"(rescale it)? Otherwise raise max_attempts or friction, or lower min_width "
            f"({min_width * 1e3:g} mm)")
    if len(accepted) < count:
        warnings.warn(f"found only {len(accepted)} of {count} grasps in {attempts} attempts "
                      f"(rejections: {dict(rejections)}); raise max_attempts for more",
                      SoftGraspWarning, stacklevel=2)
    X_all = np.array([item[0] for item in accepted])
    return GraspCandidates(
        poses=np.array([matrix_to_pose(X) for X in X_all]), X_object_grasp=X_all,
        contact_points=np.array([item[1] for item in accepted]),
        contact_normals=np.array([item[2] for item in accepted]),
        widths=np.array([item[3] for item in accepted]),
        roll_angles=np.array([item[4] for item in accepted]),
        attempt_ids=np.array([item[5] for item in accepted], dtype=np.int64),
        seed_entropy=int(root.entropy),  # type: ignore[arg-type]  # an int seed here
        attempts=attempts, rejections=rejections)
