"""Barrier contact, friction and CCD through ipctk. No other softgrasp module imports ipctk.

Everything here works on *collision vertices*: the object's surface vertices first (in the order
of ``TetMesh.surface_vertex_ids``), then finger 0's box vertices, then finger 1's. The caller maps
them to its DOFs (``V = V_rest + reshape(J q)``, gradient ``J^T g``, Hessian ``J^T H J``).

The platform is a flag of each call (its layer is built once and selected), and the friction
linearisation of a solve is a :class:`ContactEnergy` value made per solve, so nothing here
changes as a simulation goes on (``docs/engine.md#contact``).

ipctk 1.6.1 traps handled here (``docs/engine.md#ipctk-traps``):

* ``NormalCollisions.build(mesh, V, dhat)`` inflates boxes by d^/2 and misses plane-vertex pairs
  with d^/2 < d < d^, so the barrier jumps. Every build here goes through ``Candidates`` built
  with ``inflation_radius=dhat``.
* ``Hyperplane`` takes positional (normal, origin); the reverse order gives a zero normal and NaN
  distances. :func:`make_plane` is the only constructor used and checks the result.
* Python-callable ``CollisionFilter`` objects deadlock with more than one TBB thread: only the
  C++ factories are used (``make_static_obstacle_filter``, ``make_vertex_patches_filter``).
* Collision elements are borrowed references into their container (segfault when they outlive
  it). This module never keeps an element; per-finger data come from whole-container calls on
  per-finger filtered meshes. What leaves it are numpy arrays and :class:`ContactEnergy`
  objects, which hold whole containers only.
* ``use_physical_barrier=True`` with ``use_area_weighting=True`` and ``IMPROVED_MAX_APPROX``:
  kappa is a pressure [Pa], forces are in N, independent of the mesh density.
* Plane-vertex pairs ignore the collision filter and count vertices *below* the plane as
  colliding, so the platform plane lives on a second collision mesh that holds only the object
  surface (the fingers never see the platform, as in DefGraspSim).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import ipctk
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidConfigError

PINNED_IPCTK = "1.6.1"

if ipctk.__version__ != PINNED_IPCTK:  # the API and several defaults move between releases
    raise ImportError(f"softgrasp.sim is written for ipctk {PINNED_IPCTK}, found "
                      f"{ipctk.__version__}; install ipctk=={PINNED_IPCTK}")

__all__ = ["PINNED_IPCTK", "ContactEnergy", "ContactModel", "ContactReport", "get_threads",
           "ipctk_version", "make_plane", "plane_distances", "set_threads", "summed_hessian"]

_PSD = ipctk.PSDProjectionMethod.CLAMP
CCD_SKIP_FRACTION = 0.5
"""The CCD narrow phase is skipped when twice the largest vertex motion of a step is below this
fraction of the current clearance (the step cannot close more than half of the gap)."""


def ipctk_version() -> str:
    """The installed ipctk version."""
    return str(ipctk.__version__)


def set_threads(count: int) -> None:
    """Let ipctk use ``count`` threads (process-wide; called only by
    :func:`softgrasp.sim.threads.configure_threads`)."""
    ipctk.set_num_threads(int(count))


def get_threads() -> int:
    """The number of threads ipctk uses."""
    return int(ipctk.get_num_threads())


def make_plane(normal: ArrayLike, origin: ArrayLike) -> ipctk.Hyperplane:
    """An ipctk plane through ``origin`` [m] with unit ``normal`` pointing to the free side.

    ipctk 1.6.1 takes (normal, origin) as *positional* arguments; swapping them silently yields a
    zero normal and NaN distances, so the result is checked here.
    """
    n = np.asarray(normal, dtype=float).reshape(3)
    o = np.asarray(origin, dtype=float).reshape(3)
    length = np.linalg.norm(n)
    if not (np.isfinite(n).all() and np.isfinite(o).all() and length > 0):
        raise InvalidConfigError(f"plane needs a finite non-zero normal and origin, got {n}, {o}")
    plane = ipctk.Hyperplane(n / length, o)
    if not np.allclose(np.asarray(plane.normal()).ravel(), n / length):
        raise RuntimeError("ipctk.Hyperplane did not keep the normal; check the argument order")
    return plane


def plane_distances(plane: ipctk.Hyperplane, points: ArrayLike) -> NDArray[np.float64]:
    """Signed distances [m] of points (k, 3) to an ipctk plane (positive on the normal side)."""
    n = np.asarray(plane.normal(), dtype=float).ravel()
    o = np.asarray(plane.origin(), dtype=float).ravel()
    return (np.asarray(points, dtype=float) - o) @ n


_COLLISION_PRIMITIVES = (
    ("vv_collisions", ("vertex", "vertex0_id"), ("vertex", "vertex1_id")),
    ("ev_collisions", ("edge", "edge_id"), ("vertex", "vertex_id")),
    ("ee_collisions", ("edge", "edge0_id"), ("edge", "edge1_id")),
    ("fv_collisions", ("face", "face_id"), ("vertex", "vertex_id")),
)
"""Each kind of normal collision: its list in ``NormalCollisions`` and its two primitives."""


def _new_collisions() -> ipctk.NormalCollisions:
    collisions = ipctk.NormalCollisions()
    collisions.use_area_weighting = True
    collisions.collision_set_type = ipctk.NormalCollisions.CollisionSetType.IMPROVED_MAX_APPROX
    return collisions


@dataclass(frozen=True, eq=False)
class ContactReport:
    """Contact forces at one state, aggregated per object surface vertex (plain arrays).

    Attributes:
        finger_normal: Barrier force of finger k on each object surface vertex [N],
            shape (2, surface_count, 3).
        finger_friction: Friction force of finger k on each object surface vertex [N],
            shape (2, surface_count, 3).
        finger_total: Net contact force (barrier + friction) the object exerts on finger k [N],
            shape (2, 3).
        ground_normal: Platform barrier force on each object surface vertex [N],
            shape (surface_count, 3).
        ground_friction: Platform friction force on each object surface vertex [N],
            shape (surface_count, 3).
        min_distance: Smallest finger-object distance [m] (inf without finger contact).
    """

    finger_normal: NDArray[np.float64]
    finger_friction: NDArray[np.float64]
    finger_total: NDArray[np.float64]
    ground_normal: NDArray[np.float64]
    ground_friction: NDArray[np.float64]
    min_distance: float


PLANE_CANDIDATE_MARGIN = 1e-6
"""Relative margin on d^ with which :meth:`_Layer.candidates` picks plane-vertex candidates: a
superset of ipctk's (its collision sets keep only pairs within d^), so they build the same sets."""


SUPERSET_INFLATION = 1.0
"""Inflation radius of a solve's candidate superset, in d^ (:meth:`ContactEnergy._anchored`).
ipctk inflates every primitive's box by the radius r, so candidates hold every pair closer than
2 r; a pair's distance changes by at most twice the largest vertex motion, so candidates built
at anchor positions hold every pair within d^ at any positions whose vertices are all within
r - d^ / 2 of the anchor (the superset's reach: d^ / 2 at r = d^, the radius every candidate
set here has used, so the narrow phase costs what it did)."""

FIRST_SEARCH_DHATS = 2.0
"""Radius of :meth:`ContactModel.finger_distance`'s first query, in d^."""

LAYER_CACHE_SIZE = 2
"""Collision sets each layer keeps (the report needs those at a step's result and at its
friction lag, which the previous step's report built)."""


class _Layer:
    """One collision mesh (build-time). It keeps the collision sets of the last positions it
    built them for from scratch (:meth:`collisions`): a cache, a function of its keys, which
    lets the friction's tangential sets and the next step's report reuse the set a solve or a
    report built at the same positions.

    A layer with a ``plane`` holds only plane-vertex pairs (the platform layer: every other pair
    is filtered out), and its candidates are the vertices near the plane, found with NumPy: the
    same candidates, in the same (vertex) order, as ipctk's broad phase keeps, which spends its
    time on the object's own primitive pairs only to filter them all out.
    """

    def __init__(self, mesh: ipctk.CollisionMesh, dhat: float, rows: slice,
                 plane: ipctk.Hyperplane | None = None,
                 source: Callable[[NDArray], ipctk.NormalCollisions] | None = None):
        self.mesh = mesh
        self.dhat = dhat
        self.rows = rows  # the collision vertices this mesh holds
        self.plane = plane
        self.source = source  # builds the sets from scratch instead of a broad phase here
        # (positions, candidates or None, collisions), most recent last
        self._last: list[tuple[NDArray, ipctk.Candidates | None, ipctk.NormalCollisions]] = []
        if plane is not None:
            self._normal = np.asarray(plane.normal(), dtype=float).ravel()
            self._offset = float(self._normal @ np.asarray(plane.origin(), dtype=float).ravel())

    def candidates(self, positions: NDArray, end: NDArray | None = None, *,
                   inflation: float | None = None) -> ipctk.Candidates:
        """Candidates (inflation d^, or ``inflation`` [m] for a layer without a plane) at
        ``positions``, or of the linear sweep to ``end``."""
        candidates = ipctk.Candidates()
        if self.plane is None:
            radius = self.dhat if inflation is None else inflation
            if end is None:
                candidates.build(self.mesh, positions, radius)  # inflation_radius
            else:
                candidates.build(self.mesh, positions, end, inflation_radius=radius)
            return candidates
        # The signed distance is affine along a linear sweep: its minimum is at an end.
        distance = positions @ self._normal - self._offset
        if end is not None:
            distance = np.minimum(distance, end @ self._normal - self._offset)
        near = np.flatnonzero(distance < self.dhat * (1.0 + PLANE_CANDIDATE_MARGIN))
        plane = self.plane
        candidates.pv_candidates = [ipctk.PlaneVertexCandidate(plane, int(i)) for i in near]
        return candidates

    def build(self, positions: NDArray, candidates: ipctk.Candidates | None = None
              ) -> ipctk.NormalCollisions:
        """The collision set at ``positions`` from ``candidates`` (default: built here)."""
        if candidates is None:
            candidates = self.candidates(positions)
        collisions = _new_collisions()
        collisions.build(candidates, self.mesh, positions, self.dhat)
        return collisions

    def collisions(self, positions: NDArray) -> ipctk.NormalCollisions:
        """The collision set at ``positions`` built from scratch (from the layer's ``source``
        when it has one, else from candidates at ``positions``), reused for the same positions
        (read-only use)."""
        for i, entry in enumerate(self._last):
            if np.array_equal(entry[0], positions):
                self._last.append(self._last.pop(i))
                return entry[2]
        if self.source is not None:
            candidates, collisions = None, self.source(positions)
        else:
            candidates = self.candidates(positions)
            collisions = self.build(positions, candidates)
        self._last = [*self._last[1 - LAYER_CACHE_SIZE:],
                      (np.array(positions), candidates, collisions)]
        return collisions

    def candidates_at(self, positions: NDArray) -> ipctk.Candidates:
        """The candidates (inflation d^) :meth:`collisions` built its set at ``positions``
        from, or new ones (a layer with a plane or a ``source`` builds them anew)."""
        for entry in self._last:
            if entry[1] is not None and np.array_equal(entry[0], positions):
                return entry[1]
        return self.candidates(positions)


class _Friction:
    """Lagged friction of one linearisation: normal forces and tangent bases at
    ``lag_positions``, slip measured from ``reference``. The tangential collision set of each
    layer is built on first use (a deterministic function of the lag positions)."""

    def __init__(self, model: ContactModel, lag_positions: NDArray, reference: NDArray):
        self.model = model
        self.lag_positions = lag_positions
        self.reference = reference
        self._tangential: dict[int, ipctk.TangentialCollisions] = {}
        self._superset: dict[int, ipctk.Candidates | None] = {}
        self.superset_builds = 0  # supersets taken (from the layer's cache or built; tests)

    def superset(self, layer: _Layer) -> ipctk.Candidates | None:
        """The layer's candidate superset (:data:`SUPERSET_INFLATION`) anchored at the lag
        positions, None for a plane layer: the first anchor of every solve lagged here (a
        function of the lag; at inflation d^ the candidates of the layer's own sets there, so
        the sets built from it at the lag are those built from scratch)."""
        key = id(layer)
        if key not in self._superset:
            superset = None
            if layer.plane is None:
                v = np.asfortranarray(self.lag_positions[layer.rows])
                # At inflation d^ the superset is the candidates of the lag's own sets, which
                # the previous step's report built (its result is this lag).
                superset = (layer.candidates_at(v) if SUPERSET_INFLATION == 1.0 else
                            layer.candidates(v, inflation=SUPERSET_INFLATION * self.model.dhat))
                self.superset_builds += 1
            self._superset[key] = superset
        return self._superset[key]

    def matches(self, lag_positions: NDArray, reference: NDArray) -> bool:
        return ((lag_positions is self.lag_positions
                 or np.array_equal(lag_positions, self.lag_positions))
                and (reference is self.reference or np.array_equal(reference, self.reference)))

    def tangential(self, layer: _Layer) -> ipctk.TangentialCollisions:
        key = id(layer)
        if key not in self._tangential:
            tangential = ipctk.TangentialCollisions()
            model = self.model
            if model.friction > 0:
                v = np.asfortranarray(self.lag_positions[layer.rows])
                tangential.build(layer.mesh, v, layer.collisions(v), model.barrier,
                                 model.friction)
            self._tangential[key] = tangential
        return self._tangential[key]

    def slip(self, positions: NDArray, layer: _Layer) -> NDArray:
        """Friction "velocity" of the layer's vertices: displacement since the reference."""
        return np.asfortranarray(positions - self.reference[layer.rows])


class ContactModel:
    """IPC barrier + lagged friction between a soft object and two rigid fingers (+ platform).

    Built once; it holds the collision meshes and potentials and no state that evolves: the
    friction linearisation and the per-solve collision-set cache live in :class:`ContactEnergy`
    values (one per solve), and the platform is a flag of every call.

    Args:
        object_surface: Rest positions of the object's surface vertices [m], (surface_count, 3).
        object_faces: Outward surface triangles in surface-local ids, (face_count, 3).
        fingers: Two (vertices (v, 3) [m], faces (f, 3)) finger surfaces at their rest placement.
        plane: (normal, origin) of the platform plane seen by the object only, or None.
        dhat: Barrier activation distance [m].
        barrier_stiffness: kappa [Pa].
        friction: Coulomb coefficient mu (0 disables friction).
        eps_v: Friction smoothing displacement [m].
    """

    def __init__(self, object_surface: ArrayLike, object_faces: ArrayLike,
                 fingers: Sequence[tuple[ArrayLike, ArrayLike]], *,
                 plane: tuple[ArrayLike, ArrayLike] | None, dhat: float,
                 barrier_stiffness: float, friction: float, eps_v: float):
        surface = np.asarray(object_surface, dtype=float)
        faces = [np.asarray(object_faces, dtype=np.int64)]
        blocks = [surface]
        offset = len(surface)
        self.surface_count = len(surface)
        self.finger_slices: list[slice] = []
        for vertices, finger_faces in fingers:
            v = np.asarray(vertices, dtype=float)
            blocks.append(v)
            faces.append(np.asarray(finger_faces, dtype=np.int64) + offset)
            self.finger_slices.append(slice(offset, offset + len(v)))
            offset += len(v)
        self.rest_positions = np.vstack(blocks)
        self.rest_positions.flags.writeable = False
        self.vertex_count = offset
        self.faces = np.ascontiguousarray(np.vstack(faces), dtype=np.int32)
        self._object_faces = faces[0]
        self._finger_faces = faces[1:]
        self.edges = ipctk.edges(self.faces)
        self.dhat = float(dhat)
        self.barrier_stiffness = float(barrier_stiffness)
        self.friction = float(friction)
        self.barrier = ipctk.BarrierPotential(self.dhat, self.barrier_stiffness,
                                              use_physical_barrier=True)
        self.friction_potential = ipctk.FrictionPotential(float(eps_v))
        everything = slice(0, self.vertex_count)

        main = ipctk.CollisionMesh(self.rest_positions, self.edges, self.faces)
        # Finger-finger pairs are out (both fingers are "static" obstacles of the object).
        main.can_collide = ipctk.make_static_obstacle_filter(self.surface_count)
        self._main = _Layer(main, self.dhat, everything)
        self._ground: _Layer | None = None
        self.plane = None
        if plane is not None:
            self.plane = make_plane(*plane)
            object_faces32 = np.ascontiguousarray(faces[0], dtype=np.int32)
            ground = ipctk.CollisionMesh(surface, ipctk.edges(object_faces32), object_faces32)
            # Only plane-vertex pairs: every object-object pair is blocked (same patch); object
            # self-contact is counted once, on the main mesh.
            ground.can_collide = ipctk.make_vertex_patches_filter(
                np.zeros(self.surface_count, dtype=np.int32))
            ground.planes = [self.plane]
            self._ground = _Layer(ground, self.dhat, slice(0, self.surface_count),
                                  plane=self.plane)
        # Per-finger meshes (object <-> finger k only) for the contact report; their sets are
        # the main set's pairs with finger k (one broad phase for both, _finger_sets).
        finger_of = np.full(self.vertex_count, -1, dtype=np.int64)
        for k, rows in enumerate(self.finger_slices):
            finger_of[rows] = k
        self._finger_of = {"vertex": finger_of, "edge": finger_of[self.edges].max(axis=1),
                           "face": finger_of[self.faces].max(axis=1)}
        self._split: tuple[ipctk.NormalCollisions, list[ipctk.NormalCollisions]] | None = None
        self._finger_layers = []
        for k in range(len(self.finger_slices)):
            patches_a = np.zeros(self.vertex_count, dtype=np.int32)
            patches_a[self.surface_count:] = 1                   # blocks obj-obj, finger-finger
            patches_b = np.zeros(self.vertex_count, dtype=np.int32)
            patches_b[self.finger_slices[k]] = 1                 # blocks obj-(other finger)
            mesh = ipctk.CollisionMesh(self.rest_positions, self.edges, self.faces)
            mesh.can_collide = (ipctk.make_vertex_patches_filter(patches_a)
                                & ipctk.make_vertex_patches_filter(patches_b))
            self._finger_layers.append(_Layer(mesh, self.dhat, everything,
                                              source=functools.partial(self._finger_set, k)))
        # A cache, not state: the last friction linearisation, so that the report of a solved
        # step reuses its tangential sets (the same lag always builds the same sets).
        self._last_friction: _Friction | None = None

    def _finger_set(self, finger: int, positions: NDArray) -> ipctk.NormalCollisions:
        """Finger ``finger``'s collision set at collision positions: the pairs of the main
        set (built from scratch) with that finger's primitives, in the main set's order. A
        collision's weight and potential depend on its own pair only, so this is the set a
        broad phase on the finger's own filtered mesh builds (tested)."""
        full = self._main.collisions(positions)
        if self._split is None or self._split[0] is not full:
            parts = [_new_collisions() for _ in self.finger_slices]
            of = self._finger_of
            for name, (kind_a, id_a), (kind_b, id_b) in _COLLISION_PRIMITIVES:
                kept: list[list] = [[] for _ in parts]
                for element in getattr(full, name):
                    k = max(of[kind_a][getattr(element, id_a)],
                            of[kind_b][getattr(element, id_b)])
                    if k >= 0:
                        kept[k].append(element)
                for part, elements in zip(parts, kept, strict=True):
                    setattr(part, name, elements)  # copied into the part (an owner)
            self._split = (full, parts)
        return self._split[1][finger]

    @property
    def has_platform(self) -> bool:
        """Whether the model has a platform layer (selected per call by ``platform``)."""
        return self._ground is not None

    def _layers(self, platform: bool) -> list[_Layer]:
        if not platform:
            return [self._main]
        if self._ground is None:
            raise InvalidConfigError("platform contact was asked for, but the scene has no "
                                     "platform; pass platform=False (or build the scene with "
                                     "platform=True)")
        return [self._main, self._ground]

    def _friction(self, lag_positions: ArrayLike, reference: ArrayLike | None) -> _Friction:
        lag = np.asarray(lag_positions, dtype=float)
        ref = lag if reference is None else np.asarray(reference, dtype=float)
        if lag.shape != (self.vertex_count, 3) or ref.shape != lag.shape:
            raise InvalidConfigError(
                f"friction lag and reference must be ({self.vertex_count}, 3) collision-vertex "
                f"positions, got {lag.shape} and {ref.shape}")
        cached = self._last_friction
        if cached is not None and cached.matches(lag, ref):
            return cached
        self._last_friction = _Friction(self, lag.copy(), ref.copy())
        return self._last_friction

    # ------------------------------------------------------------------ energy of one solve
    def energy_term(self, lag_positions: ArrayLike, reference: ArrayLike | None = None, *,
                    platform: bool) -> ContactEnergy:
        """The contact energy of one solve, friction lagged at ``lag_positions``.

        Args:
            lag_positions: Collision-vertex positions (vertex_count, 3) [m] whose normal forces
                and contact frames define the friction.
            reference: Positions the friction "velocity" is measured from (displacement per
                step, h = 1); defaults to ``lag_positions`` (the previous step). Pass an
                anchored state to hold without creep.
            platform: Include the platform layer (the scene must have one).
        """
        return ContactEnergy(self, self._friction(lag_positions, reference),
                             self._layers(platform))

    def collision_count(self, positions: ArrayLike, *, platform: bool) -> int:
        """Number of active normal collisions (selected layers) at positions (vertex_count, 3)."""
        v = np.asarray(positions, dtype=float)
        return sum(len(layer.collisions(np.asfortranarray(v[layer.rows])))
                   for layer in self._layers(platform))

    def has_intersections(self, positions: ArrayLike) -> bool:
        """Whether any finger/object triangles intersect at positions (vertex_count, 3)."""
        return bool(ipctk.has_intersections(self._main.mesh,
                                            np.asfortranarray(positions, dtype=float)))

    def finger_distance(self, positions: ArrayLike, finger: int, *, search: float) -> float:
        """Smallest distance [m] between the object and finger k, inf if above ``search``.

        Measured on a mesh of finger k and the object triangles whose boxes come within the
        search radius of the finger's box, built per query: a large radius makes a broad phase
        over the whole object enumerate (and filter out) every pair of nearby object
        primitives. Every object primitive within the radius of the finger belongs to one of
        those triangles, and each pair's distance is the same computation on either mesh, so
        the minimum is the one over the whole object. A first query within
        ``FIRST_SEARCH_DHATS`` d^ finds the distance of a finger that is about to touch (the
        approach's last queries) among far fewer pairs; the minimum is the same whichever
        radius finds it.
        """
        v = np.asarray(positions, dtype=float)
        first = FIRST_SEARCH_DHATS * self.dhat
        if first < search:
            distance = self._finger_distance(v, finger, first)
            if np.isfinite(distance):
                return distance
        return self._finger_distance(v, finger, search)

    def _finger_distance(self, v: NDArray, finger: int, search: float) -> float:
        finger_vertices = v[self.finger_slices[finger]]
        low = finger_vertices.min(axis=0) - search
        high = finger_vertices.max(axis=0) + search
        triangles = v[self._object_faces]                             # (f, 3, 3)
        near = ((triangles.min(axis=1) <= high) & (triangles.max(axis=1) >= low)).all(axis=1)
        if not near.any():
            return float("inf")
        object_faces = self._object_faces[near]
        object_ids = np.unique(object_faces)
        finger_ids = np.arange(self.finger_slices[finger].start, self.finger_slices[finger].stop)
        ids = np.concatenate([object_ids, finger_ids])
        local = np.full(self.vertex_count, -1, dtype=np.int64)
        local[ids] = np.arange(len(ids))
        faces = np.ascontiguousarray(
            local[np.vstack([object_faces, self._finger_faces[finger]])], dtype=np.int32)
        mesh = ipctk.CollisionMesh(np.asarray(self.rest_positions[ids]), ipctk.edges(faces),
                                   faces)
        patches = np.zeros(len(ids), dtype=np.int32)
        patches[len(object_ids):] = 1  # object-finger pairs only
        mesh.can_collide = ipctk.make_vertex_patches_filter(patches)
        sub = np.asfortranarray(v[ids])
        candidates = ipctk.Candidates()
        candidates.build(mesh, sub, search)
        collisions = _new_collisions()
        collisions.build(candidates, mesh, sub, search)
        if len(collisions) == 0:
            return float("inf")
        return float(np.sqrt(collisions.compute_minimum_distance(mesh, sub)))

    # ------------------------------------------------------------------ contact report
    def report(self, positions: ArrayLike, *, lag_positions: ArrayLike | None = None,
               reference: ArrayLike | None = None, platform: bool) -> ContactReport:
        """Per-vertex contact forces at positions (vertex_count, 3) (see :class:`ContactReport`).

        Friction forces are those of the friction lagged at ``lag_positions`` with slip from
        ``reference`` (as in :meth:`energy_term`); without a lag (None) there is no slip and
        the friction forces are zero.

        Per-finger forces come from whole collision sets on per-finger filtered meshes, so the
        sum over a finger's object vertices is exactly minus the force on that finger (each
        collision potential is translation invariant). Forces are aggregated per vertex, never
        per collision: IMPROVED_MAX_APPROX has negative-weight correction pairs.
        """
        v = np.asarray(positions, dtype=float)
        # Without a lag there is no slip, and so no friction force: skip building its sets.
        friction = None if lag_positions is None else self._friction(lag_positions, reference)
        ground = self._layers(platform)[1] if platform else None
        ns = self.surface_count
        vf = np.asfortranarray(v)
        fingers = len(self._finger_layers)
        normal = np.zeros((fingers, ns, 3))
        frictions = np.zeros((fingers, ns, 3))
        total = np.zeros((fingers, 3))
        min_distance = float("inf")
        for k, layer in enumerate(self._finger_layers):
            # The lag's sets first: the previous step's report built them (its positions are
            # this step's lag), and the layer's cache keeps them until this build.
            tangential = None if friction is None else friction.tangential(layer)
            collisions = layer.collisions(vf)
            g_n = np.asarray(self.barrier.gradient(collisions, layer.mesh, vf)).reshape(-1, 3)
            g_f = np.zeros_like(g_n)
            if friction is not None and tangential is not None and self.friction > 0 \
                    and len(tangential):
                g_f = np.asarray(self.friction_potential.gradient(
                    tangential, layer.mesh, friction.slip(v, layer))).reshape(-1, 3)
            normal[k] = -g_n[:ns]
            frictions[k] = -g_f[:ns]
            total[k] = -(g_n + g_f)[self.finger_slices[k]].sum(axis=0)
            if len(collisions):
                min_distance = min(min_distance, float(np.sqrt(
                    collisions.compute_minimum_distance(layer.mesh, vf))))
        ground_normal = np.zeros((ns, 3))
        ground_friction = np.zeros((ns, 3))
        if ground is not None:
            vs = np.asfortranarray(v[:ns])
            collisions = ground.collisions(vs)
            ground_normal = -np.asarray(self.barrier.gradient(collisions, ground.mesh, vs)
                                        ).reshape(-1, 3)
            if friction is not None and self.friction > 0 and len(friction.tangential(ground)):
                ground_friction = -np.asarray(self.friction_potential.gradient(
                    friction.tangential(ground), ground.mesh, friction.slip(vs, ground))
                ).reshape(-1, 3)
        return ContactReport(normal, frictions, total, ground_normal, ground_friction,
                             min_distance)


def summed_hessian(hessians: Sequence[sp.csc_matrix], size: int) -> sp.csc_matrix:
    """The sum (size, size) CSC of the potentials' Hessians of
    :meth:`ContactEnergy.derivatives`, each padded from the first collision DOFs, in order."""
    hess = sp.csc_matrix((size, size))
    for h in hessians:
        if h.shape[0] != size:
            h = sp.block_diag((h, sp.csc_matrix((size - h.shape[0],) * 2)), format="csc")
        hess = hess + h
    return hess


class ContactEnergy:
    """Barrier + lagged friction energy of one solve (made by :meth:`ContactModel.energy_term`).

    It caches the collision sets of the last positions it was evaluated at. The object-finger
    layer's sets come from one candidate superset (:data:`SUPERSET_INFLATION`) anchored where the
    solve first needs it (the friction lag's positions, :meth:`_Friction.superset`) and built
    again, anchored at the new positions, only when an iterate or a line search leaves its
    reach; a sweep that spans more than that uses its own sweep candidates (as ipctk's example
    solver does). Every cache dies with the solve, so a solve is a function of its arguments
    and never sees what an earlier one evaluated (the layers' own cache holds sets built from
    scratch, which are the same whoever builds them).
    """

    def __init__(self, model: ContactModel, friction: _Friction, layers: list[_Layer]):
        self.model = model
        self.friction = friction
        self.layers = layers
        self._sweep: tuple[NDArray, NDArray] | None = None
        self._line_candidates: list[ipctk.Candidates] | None = None
        self._cache: tuple[NDArray, list[ipctk.NormalCollisions]] | None = None
        self._anchor: tuple[NDArray, list[ipctk.Candidates | None]] | None = None
        self._reach = (SUPERSET_INFLATION - 0.5) * model.dhat
        self.superset_builds = 0  # broad phases of the superset (for benchmarks and tests)

    @property
    def platform(self) -> bool:
        """Whether the platform layer is included."""
        return len(self.layers) > 1

    def _within_reach(self, positions: NDArray, anchor: NDArray) -> bool:
        """Whether every vertex of ``positions`` is within the superset's reach of ``anchor``."""
        return float(np.square(positions - anchor).sum(axis=1).max(initial=0.0)) \
            <= self._reach ** 2

    def _anchored(self, *positions: NDArray) -> list[ipctk.Candidates | None] | None:
        """Per layer (None for a plane layer), candidates that hold every pair within d^ at
        each of ``positions`` and on the segments between them: the current superset, or a new
        one anchored at ``positions[0]``; None when the positions lie farther apart than the
        reach (the caller then builds its own)."""
        if self._anchor is None:  # the lag's superset first: the friction is built from it
            self._anchor = (self.friction.lag_positions,
                            [self.friction.superset(layer) for layer in self.layers])
        if all(self._within_reach(p, self._anchor[0]) for p in positions):
            return self._anchor[1]
        start = positions[0]
        if not all(self._within_reach(p, start) for p in positions[1:]):
            return None
        inflation = SUPERSET_INFLATION * self.model.dhat
        candidates = [None if layer.plane is not None else layer.candidates(
            np.asfortranarray(start[layer.rows]), inflation=inflation) for layer in self.layers]
        self.superset_builds += 1
        self._anchor = (start.copy(), candidates)
        return candidates

    def _sets(self, positions: NDArray) -> list[ipctk.NormalCollisions]:
        if self._cache is not None and np.array_equal(positions, self._cache[0]):
            return self._cache[1]
        if self._sweep is not None:
            candidates: list[ipctk.Candidates | None] = list(self._sweep_candidates())
        else:
            candidates = list(self._anchored(positions) or [None] * len(self.layers))
        sets = []
        for layer, cand in zip(self.layers, candidates, strict=True):
            v = np.asfortranarray(positions[layer.rows])
            sets.append(layer.collisions(v) if cand is None else layer.build(v, cand))
        self._cache = (positions.copy(), sets)
        return sets

    def collision_count(self, positions: ArrayLike) -> int:
        """Number of active normal collisions at positions (vertex_count, 3)."""
        return sum(len(c) for c in self._sets(np.asarray(positions, dtype=float)))

    def energy(self, positions: ArrayLike) -> float:
        """Barrier + friction energy [J] at collision-vertex positions (vertex_count, 3)."""
        v = np.asarray(positions, dtype=float)
        model, friction = self.model, self.friction
        value = 0.0
        for layer, collisions in zip(self.layers, self._sets(v), strict=True):
            vr = np.asfortranarray(v[layer.rows])
            value += model.barrier(collisions, layer.mesh, vr)
            tangential = friction.tangential(layer)
            if model.friction > 0 and len(tangential):
                value += model.friction_potential(tangential, layer.mesh,
                                                  friction.slip(vr, layer))
        return float(value)

    def _potentials(self, v: NDArray) -> list[tuple[Any, Any, ipctk.CollisionMesh, NDArray,
                                                     slice]]:
        """(potential, its collision set, mesh, its argument, the DOFs it acts on) of each
        potential at collision positions ``v``, in the order they are summed: barrier, then
        friction, per layer."""
        model, friction = self.model, self.friction
        terms = []
        for layer, collisions in zip(self.layers, self._sets(v), strict=True):
            rows = layer.rows
            vr = np.asfortranarray(v[rows])
            dof = slice(3 * rows.start, 3 * rows.stop)
            terms.append((model.barrier, collisions, layer.mesh, vr, dof))
            tangential = friction.tangential(layer)
            if model.friction > 0 and len(tangential):
                terms.append((model.friction_potential, tangential, layer.mesh,
                              friction.slip(vr, layer), dof))
        return terms

    def derivatives(self, positions: ArrayLike, *, hessians: bool = True
                    ) -> tuple[float, NDArray[np.float64], list[sp.csc_matrix]]:
        """Energy [J], gradient [N] (3 vertex_count,) and the PSD-projected Hessian [N/m] of
        each potential (barrier, then friction, per layer) in the order they are summed, or no
        Hessians with ``hessians=False``.

        Each Hessian is (3 k, 3 k) CSC over the layer's k collision vertices, which are the
        first k (every layer's ``rows`` starts at 0).
        """
        value = 0.0
        grad = np.zeros(3 * self.model.vertex_count)
        parts_hessians = []
        for potential, cset, mesh, x, dof in self._potentials(np.asarray(positions, float)):
            value += potential(cset, mesh, x)
            grad[dof] += potential.gradient(cset, mesh, x)
            if hessians:
                parts_hessians.append(potential.hessian(cset, mesh, x, _PSD))
        return float(value), grad, parts_hessians

    def hessians(self, positions: ArrayLike) -> list[sp.csc_matrix]:
        """The Hessians of :meth:`derivatives` alone (no energy or gradient evaluated)."""
        return [potential.hessian(cset, mesh, x, _PSD) for potential, cset, mesh, x, _
                in self._potentials(np.asarray(positions, float))]

    def energy_gradient_hessian(self, positions: ArrayLike, *, hessian: bool = True
                                ) -> tuple[float, NDArray[np.float64], sp.csc_matrix | None]:
        """Energy [J], gradient [N] (3 vertex_count,) and PSD-projected Hessian [N/m].

        The Hessian (3 vertex_count, 3 vertex_count) CSC is None when ``hessian`` is False.
        """
        value, grad, parts = self.derivatives(positions, hessians=hessian)
        if not hessian:
            return value, grad, None
        return value, grad, summed_hessian(parts, len(grad))

    # ------------------------------------------------------------------ CCD
    def begin_line_search(self, start: ArrayLike, end: ArrayLike) -> float:
        """Largest collision-free fraction of the linear motion start -> end, in [0, 1].

        The sweep candidates (inflation d^), which the following :meth:`energy` calls reuse
        until :meth:`end_line_search`, are built when the exact CCD or the first energy needs
        them: a converged solve's last step, whose CCD the bound below settles, needs none.
        """
        v0 = np.asarray(start, dtype=float)
        v1 = np.asarray(end, dtype=float)
        # No two primitives can meet when every vertex moves by less than a quarter of the
        # smallest gap (a point-triangle or edge-edge distance changes by at most twice the
        # largest vertex motion), so the narrow phase, most of the CCD's cost, is skipped then.
        motion = float(np.sqrt((np.square(v1 - v0).sum(axis=1)).max(initial=0.0)))
        exact = 2.0 * motion >= CCD_SKIP_FRACTION * self.clearance(v0)
        self._sweep = (v0, v1)
        self._line_candidates = None
        self._cache = None
        step = 1.0
        if exact:
            for layer, cand in zip(self.layers, self._sweep_candidates(), strict=True):
                step = min(step, cand.compute_collision_free_stepsize(
                    layer.mesh, np.asfortranarray(v0[layer.rows]),
                    np.asfortranarray(v1[layer.rows])))
        return float(step)

    def _sweep_candidates(self) -> list[ipctk.Candidates]:
        if self._line_candidates is None:
            assert self._sweep is not None  # only between begin and end of a line search
            v0, v1 = self._sweep
            anchored = self._anchored(v0, v1) or [None] * len(self.layers)
            self._line_candidates = [
                cand if cand is not None else layer.candidates(
                    np.asfortranarray(v0[layer.rows]), np.asfortranarray(v1[layer.rows]))
                for layer, cand in zip(self.layers, anchored, strict=True)]
        return self._line_candidates

    def clearance(self, positions: ArrayLike) -> float:
        """Smallest distance [m] between any two primitives that may collide, capped at d^.

        Pairs farther apart than d^ are not in the collision sets, so d^ bounds them.
        """
        v = np.asarray(positions, dtype=float)
        gap = self.model.dhat
        for layer, collisions in zip(self.layers, self._sets(v), strict=True):
            if len(collisions):
                squared = collisions.compute_minimum_distance(
                    layer.mesh, np.asfortranarray(v[layer.rows]))
                gap = min(gap, float(np.sqrt(squared)))
        return gap

    def end_line_search(self) -> None:
        """Forget the sweep candidates of :meth:`begin_line_search`."""
        self._sweep = None
        self._line_candidates = None
