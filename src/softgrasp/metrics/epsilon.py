"""Ferrari–Canny epsilon, hull volume and force closure of an L1 GWS.

Definitions and algorithm: ``docs/metrics.md#epsilon``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from softgrasp.errors import InvalidInputError
from softgrasp.metrics._serial import singular_values
from softgrasp.tolerances import DEFAULT_TOLERANCES, Tolerances

CONVEXITY_TOL = 1e-12
"""Largest height of a neighbouring vertex above a facet (scaled units) the fast hull accepts."""


class HullStatus(enum.Enum):
    """Outcome of :func:`hull_metrics`; a zero epsilon always comes with a reason."""

    FORCE_CLOSURE = "force_closure"
    """Rank 6 and the origin strictly inside: epsilon > 0."""
    NO_WRENCHES = "no_wrenches"
    """No primitive wrenches (no contacts left after preprocessing)."""
    TOO_FEW_WRENCHES = "too_few_wrenches"
    """Fewer than 7 wrenches: no 6D interior possible."""
    RANK_DEFICIENT = "rank_deficient"
    """Affine rank < 6: the GWS has empty interior (exact, not a failure)."""
    ORIGIN_OUTSIDE = "origin_outside"
    """Full-dimensional hull, origin strictly outside (some offset < -tau_in)."""
    ORIGIN_ON_BOUNDARY = "origin_on_boundary"
    """Full-dimensional hull, origin within tau_in of a facet."""
    QHULL_FAILED = "qhull_failed"
    """qhull failed at rank 6, also when joggled: epsilon and volume are NaN."""


@dataclass(frozen=True, eq=False)
class HullResult:
    """Epsilon, volume and facets of conv(wrenches).

    Attributes:
        epsilon: Ferrari–Canny epsilon [N] (min facet distance) if force closure, else 0;
            NaN when qhull failed.
        volume: 6D hull volume [N^6]; 0 without a full-dimensional hull; NaN when qhull failed;
            inf when it passes the float range (wrenches above about 2.4e51 N).
        force_closure: Origin strictly inside a full-dimensional hull.
        status: Why (see :class:`HullStatus`).
        affine_rank: Affine rank of the wrenches (0..6).
        scale: sigma = max |W_ab| used to normalise the wrenches before qhull [N].
        facet_normals: Unit outward facet normals a_k, shape (facet_count, 6), or None.
        facet_offsets: b_k [N]: the hull is {w : a_k . w <= b_k}; b_k > 0 means the origin is
            on the inner side; shape (facet_count,), or None.
        joggled: The hull came from the ``QJ`` retry after a precision error (step 4 of
            docs/metrics.md#epsilon).
        qhull_options: Options of the accepted hull: ``"Q0"`` (fast path), ``"Qx"`` (scipy's
            default for 6D) or ``"QJ"``; empty without a hull.
    """

    epsilon: float
    volume: float
    force_closure: bool
    status: HullStatus
    affine_rank: int
    scale: float
    facet_normals: NDArray[np.float64] | None = None
    facet_offsets: NDArray[np.float64] | None = None
    joggled: bool = False
    qhull_options: str = ""

    @property
    def has_facets(self) -> bool:
        """Whether a full-dimensional hull (and hence facets) exists."""
        return self.facet_normals is not None

    def scaled(self, factor: float) -> HullResult:
        """The result for the wrenches times ``factor`` > 0, exactly: the same facets, epsilon,
        offsets and scale times ``factor``, volume times ``factor**6`` (inf past the float
        range). This is how a budget that rescales B1 (``docs/metrics.md#budgets``) reuses B1's
        hull instead of building its own.
        """
        c = float(factor)
        if not (math.isfinite(c) and c > 0):
            raise InvalidInputError(f"scale factor must be finite and > 0, got {factor}")
        offsets = None
        if self.facet_offsets is not None:
            offsets = c * self.facet_offsets
            offsets.flags.writeable = False
        with np.errstate(over="ignore"):
            volume = float(np.float64(self.volume) * np.float64(c) ** 6)
        return dataclasses.replace(self, epsilon=c * self.epsilon, volume=volume,
                                   scale=c * self.scale, facet_offsets=offsets)


def affine_rank(points: NDArray, *, rank_tol: float) -> int:
    """Affine rank of the rows of ``points``: #{s_k > rank_tol * s_1} of the centred rows."""
    if len(points) < 2:
        return 0
    singular = singular_values(points - points.mean(axis=0))
    if singular[0] <= 0:
        return 0
    return int(np.count_nonzero(singular > rank_tol * singular[0]))


def _locally_convex(points: NDArray, hull: ConvexHull) -> bool:
    """Whether every facet has each neighbour's opposite vertex within CONVEXITY_TOL below it.

    A closed triangulated boundary that is locally convex bounds a convex set (Tietze–Nakajima),
    and qhull keeps every input point inside the growing hull, so this certifies a hull built
    without merging. Cost: 6 dot products per facet, instead of one per facet and point.

    qhull's ``neighbors[f, a]`` is the facet g across the ridge opposite ``simplices[f, a]``;
    g's vertex off that ridge is then (sum of g's vertex indices) - (sum of the ridge's). The
    sums of squares must agree the same way (they do when g shares the ridge), else the
    boundary is not the closed one the certificate needs and the fast hull is refused.
    """
    neighbours, simplices = hull.neighbors, hull.simplices
    if len(simplices) == 0 or neighbours.min() < 0 or neighbours.max() >= len(simplices):
        return False
    vertex = simplices.astype(np.int64)
    square = vertex * vertex
    total, total_square = vertex.sum(axis=1), square.sum(axis=1)
    opposite = total[neighbours] - total[:, None] + vertex              # (facet_count, 6)
    shares = total_square[neighbours] - total_square[:, None] + square == opposite * opposite
    if not (shares.all() and opposite.min() >= 0 and opposite.max() < len(points)):
        return False
    equations = hull.equations
    heights = np.repeat(equations[:, -1:], opposite.shape[1], axis=1)
    for axis in range(points.shape[1]):                 # gathers of one column: no (F, 6, 6)
        heights += equations[:, axis, None] * points[:, axis][opposite]
    return bool(heights.max() <= CONVEXITY_TOL)


def _convex_hull(scaled: NDArray, fast: bool) -> tuple[ConvexHull, str]:
    """qhull without pre-merging (``Q0``, about 2x faster here) if it is certified, else default."""
    if fast:
        try:
            hull = ConvexHull(scaled, qhull_options="Q0")
            if _locally_convex(scaled, hull):
                return hull, "Q0"
        except QhullError:
            pass
    return ConvexHull(scaled), "Qx"


def hull_metrics(
    wrenches: ArrayLike,
    *,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    joggle_retry: bool = True,
    fast: bool = True,
) -> HullResult:
    """Epsilon, volume and force closure of conv(wrenches) (docs/metrics.md#epsilon).

    Steps: scale by sigma = max |W|; affine-rank check (rank < 6 returns RANK_DEFICIENT with
    epsilon = V = 0, never a joggled sliver); qhull (``Qt`` always on, no ``QJ``); force closure
    iff every facet offset exceeds ``tolerances.interior_tol`` (scaled units); epsilon = sigma *
    min offset. A qhull precision error at rank 6 is retried once with ``QJ`` (``joggled=True``)
    if ``joggle_retry``, else (or if that fails too) epsilon = V = NaN with QHULL_FAILED.

    With ``fast`` (default) qhull first runs without pre-merging (``Q0``); that hull is kept only
    if its triangulated boundary is locally convex to ``CONVEXITY_TOL`` (see
    :func:`_locally_convex`), otherwise, or on a ``QhullError``, the default options are used.
    On the grasps of ``benchmarks/metrics.py`` both give the same epsilon and volume to ~1e-14.

    Args:
        wrenches: Primitive wrenches, shape (row_count, 6), finite.
        tolerances: ``rank_tol`` and ``interior_tol`` are used.
        joggle_retry: Retry a failed hull with ``QJ``.
        fast: Try the certified ``Q0`` hull first.

    Raises:
        InvalidInputError: on a wrong shape or NaN/inf.
    """
    w = np.asarray(wrenches, dtype=float)
    if w.size == 0:
        return HullResult(0.0, 0.0, False, HullStatus.NO_WRENCHES, 0, 0.0)
    if w.ndim != 2 or w.shape[1] != 6:
        raise InvalidInputError(f"wrenches must have shape (row_count, 6), got {w.shape}")
    if not np.isfinite(w).all():
        raise InvalidInputError("wrenches contain NaN or inf")
    sigma = float(np.abs(w).max())
    if sigma == 0.0:
        return HullResult(0.0, 0.0, False, HullStatus.RANK_DEFICIENT, 0, 0.0)
    scaled = w / sigma
    rank = affine_rank(scaled, rank_tol=tolerances.rank_tol)
    if len(w) < 7:
        return HullResult(0.0, 0.0, False, HullStatus.TOO_FEW_WRENCHES, rank, sigma)
    if rank < 6:
        return HullResult(0.0, 0.0, False, HullStatus.RANK_DEFICIENT, rank, sigma)
    joggled = False
    try:
        hull, options = _convex_hull(scaled, fast)
    except QhullError:
        if not joggle_retry:
            return HullResult(math.nan, math.nan, False, HullStatus.QHULL_FAILED, rank, sigma)
        try:
            hull, options = ConvexHull(scaled, qhull_options="QJ"), "QJ"
            joggled = True
        except QhullError:
            return HullResult(math.nan, math.nan, False, HullStatus.QHULL_FAILED, rank, sigma,
                              joggled=True)
    normals = hull.equations[:, :6]
    offsets = -hull.equations[:, 6]
    smallest = float(offsets.min())
    if smallest > tolerances.interior_tol:
        status, epsilon = HullStatus.FORCE_CLOSURE, sigma * smallest
    elif smallest < -tolerances.interior_tol:
        status, epsilon = HullStatus.ORIGIN_OUTSIDE, 0.0
    else:
        status, epsilon = HullStatus.ORIGIN_ON_BOUNDARY, 0.0
    normals.flags.writeable = False
    physical_offsets = sigma * offsets
    physical_offsets.flags.writeable = False
    with np.errstate(over="ignore", under="ignore"):
        # numpy, not Python floats: sigma**6 overflows above ~2.4e51 N (inf, not OverflowError)
        volume = float(np.float64(hull.volume) * np.float64(sigma) ** 6)
    return HullResult(
        epsilon=epsilon,
        volume=volume,
        force_closure=status is HullStatus.FORCE_CLOSURE,
        status=status,
        affine_rank=rank,
        scale=sigma,
        facet_normals=normals,
        facet_offsets=physical_offsets,
        joggled=joggled,
        qhull_options=options,
    )
