"""Gravity-resistance metrics Q_sec, Q_dir and the Q_proj ablation (``docs/metrics.md#gravity``).

The grasp must balance the gravity wrench w_g(d) = m g A d, A = [I ; [c - p]_x / L], for the 16
directions d. In force coordinates this asks how large a COM load the section
F_sec = {f : A f in P'} (P' = conv(P U {0})) contains:

- Q_sec = min(rho_in(F_sec), m g r_K): distance from 0 to the border of F_sec ∩ m g K_16 (primary);
- Q_dir = min_j min(s*(d_j), m g), s*(d) = max{s >= 0 : -s A d in P'} (along the 16 rays).

Both are computed from the 6D hull facets when they exist (docs/metrics.md#hull-path: a few
mat-vecs), otherwise, and always for the L-infinity budget B3, through LPs
(docs/metrics.md#lp-path: radial LPs and a 3D Zheng-style
inner/outer iteration for rho_in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from softgrasp.constants import GRAVITY
from softgrasp.errors import InvalidInputError
from softgrasp.geometry.directions import DESERNO_16_INRADIUS, gravity_directions
from softgrasp.metrics._serial import PRODUCT_BLOCK_ROWS
from softgrasp.metrics.epsilon import HullResult, HullStatus, affine_rank, hull_metrics
from softgrasp.tolerances import DEFAULT_TOLERANCES, Tolerances
from softgrasp.wrench.gws import WrenchSpace, check_torque_scale

STANDARD_GRAVITY = GRAVITY
"""g [m/s^2] (docs/metrics.md#inputs)."""

LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
"""HiGHS tolerances: tighter than the defaults (1e-7) so LP values agree with the hull to ~1e-9."""

MAX_LEVER_RATIO = 1e6
"""Largest |c - p| / L accepted: L is the object's radius, so a COM a million radii from the
contacts means mixed units (and the facet formulas would overflow)."""

ZHENG_MAX_ITERATIONS = 200
ZHENG_GAP_REL = 1e-9
"""Bracket closure of the rho_in iteration, relative, in scaled units (docs/metrics.md#lp-path)."""
ZHENG_FLAT_TOL = 1e-9
"""Support values within this of the span / origin count as flat (scaled units)."""


@dataclass(frozen=True, eq=False)
class GravityResult:
    """Gravity-resistance metrics of one wrench space.

    Attributes:
        q_sec: min(rho_in(F_sec), m g r_K) [N] (primary Q).
        q_dir: min_j min(s*(d_j), m g) [N].
        q_sec_uncapped: rho_in(F_sec) [N].
        q_dir_uncapped: min_j s*(d_j) [N].
        radial_loads: s*(d_j) [N], the largest COM load along each direction, shape (16,).
            All 0 when the rules of docs/metrics.md#hull-path give Q = 0 from the hull (origin
            outside or on an active
            facet of P): only their minimum is defined there without LPs.
        method: ``"hull"`` (facet formulas), ``"lp"`` (LP path) or ``"none"`` (no wrenches).
        budget: Budget of the wrench space.
        flags: Notes such as ``"origin_outside"``, ``"flat_section"``, ``"lp_failed"``.
    """

    q_sec: float
    q_dir: float
    q_sec_uncapped: float
    q_dir_uncapped: float
    radial_loads: NDArray[np.float64]
    method: str
    budget: str
    flags: tuple[str, ...] = ()


def gravity_map(com: ArrayLike, reference_point: ArrayLike, torque_scale: float) -> NDArray:
    """A = [I_3 ; [c - p]_x / L], shape (6, 3): w_g(d) = m g A d (docs/metrics.md#gravity-section).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # callers check that A is finite
        r = (np.asarray(com, dtype=float) - np.asarray(reference_point, dtype=float)) / torque_scale
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return np.vstack([np.eye(3), skew])


def polytope_inradius(points: ArrayLike) -> float:
    """Distance from the origin to the border of conv(points) in R^3 (0 if not interior)."""
    hull = ConvexHull(np.asarray(points, dtype=float))
    return max(0.0, float(-hull.equations[:, -1].max()))


def _check_mass(mass: float) -> float:
    value = float(mass)
    if not (math.isfinite(value) and value > 0):
        raise InvalidInputError(f"object mass m must be finite and > 0 kg, got {mass}")
    return value


_DESERNO_16 = gravity_directions(16)
_DESERNO_16.flags.writeable = False  # built once: it is asked for on every frame


def _directions_and_inradius(directions: ArrayLike | None) -> tuple[NDArray, float]:
    if directions is None:
        return _DESERNO_16, DESERNO_16_INRADIUS
    d = np.asarray(directions, dtype=float)
    if d.ndim != 2 or d.shape[1] != 3 or not np.isfinite(d).all():
        raise InvalidInputError(f"directions must be finite, shape (j, 3), got {d.shape}")
    d = d / np.linalg.norm(d, axis=1)[:, None]
    return d, polytope_inradius(d)


try:  # HiGHS as vendored by scipy (scipy is pinned exactly); only used for warm starts
    from scipy.optimize._highspy import _core as _highs
except ImportError:  # pragma: no cover - another scipy build: fall back to linprog
    _highs = None


class _WarmModel:
    """One HiGHS model kept between solves, so each re-solve starts from the previous basis.

    Successive support / radial LPs differ only in the objective or in one column, so a warm dual
    simplex needs a few dozen pivots instead of a cold solve (5–10x faster than ``linprog``).
    """

    def __init__(self, matrix: sp.csc_matrix, col_lower: NDArray, row_lower: NDArray,
                 row_upper: NDArray):
        inf = _highs.kHighsInf
        lp = _highs.HighsLp()
        lp.num_col_, lp.num_row_ = matrix.shape[1], matrix.shape[0]
        lp.col_cost_ = np.zeros(matrix.shape[1])
        lp.col_lower_ = np.where(np.isfinite(col_lower), col_lower, -inf)
        lp.col_upper_ = np.full(matrix.shape[1], inf)
        lp.row_lower_ = np.where(np.isfinite(row_lower), row_lower, -inf)
        lp.row_upper_ = row_upper
        lp.a_matrix_.format_ = _highs.MatrixFormat.kColwise
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = matrix.shape[1], matrix.shape[0]
        lp.a_matrix_.start_, lp.a_matrix_.index_ = matrix.indptr, matrix.indices
        lp.a_matrix_.value_ = matrix.data
        self.solver = _highs._Highs()
        self.solver.setOptionValue("output_flag", False)
        self.solver.setOptionValue("presolve", "off")
        for name, value in LP_OPTIONS.items():
            self.solver.setOptionValue(name, value)
        self.solver.passModel(lp)

    def solve(self) -> NDArray | None:
        """Optimal column values, or None if HiGHS did not report an optimum."""
        self.solver.run()
        if self.solver.getModelStatus() != _highs.HighsModelStatus.kOptimal:
            return None
        return np.asarray(self.solver.getSolution().col_value)


class SectionLP:
    """LPs over the section F_sec = {f : A f in P'} in scaled units (docs/metrics.md#lp-path).

    Budgets: one row 1^T alpha <= 1 for B0/B1/B2 (L1 union), one row per contact for B3
    (Minkowski sum). Queries run on warm-started HiGHS models when available; a query that fails
    there (and every query with ``warm_start=False``) goes through ``scipy.optimize.linprog``,
    several queries as one block-diagonal LP (the blocks are independent, so the optimum of the
    sum is the optimum of every block), with one rescaled retry.

    Args:
        space: The wrench space.
        gravity_matrix: A, shape (6, 3).
        warm_start: Use the warm-started HiGHS models.
    """

    def __init__(self, space: WrenchSpace, gravity_matrix: NDArray, *, warm_start: bool = True):
        self.scale = float(np.abs(space.wrenches).max())
        self.wrenches = space.wrenches / self.scale
        self.gravity_matrix = gravity_matrix
        rows = len(self.wrenches)
        if space.budget == "B3":
            self.budget = sp.csr_matrix((np.ones(rows), (space.owner, np.arange(rows))),
                                        shape=(space.contact_count, rows))
        else:
            self.budget = sp.csr_matrix(np.ones((1, rows)))
        self.warm_start = warm_start and _highs is not None
        self.failed = False
        self._models: dict[str, _WarmModel] = {}

    def _model(self, kind: str) -> _WarmModel | None:
        """The warm model ``"support"`` (columns alpha, f) or ``"radial"`` (columns alpha, s).

        Returns None (and switches to ``linprog``) if this scipy's HiGHS bindings do not fit.
        """
        if kind not in self._models:
            # The radial s column holds placeholders, overwritten with A d for every query.
            block = -self.gravity_matrix if kind == "support" else np.ones((6, 1))
            extra, budget_rows = block.shape[1], self.budget.shape[0]
            matrix = sp.vstack([
                sp.hstack([sp.csr_matrix(self.wrenches.T), sp.csr_matrix(block)]),
                sp.hstack([self.budget, sp.csr_matrix((budget_rows, extra))]),
            ]).tocsc()
            extra_lower = -np.inf if kind == "support" else 0.0
            try:
                self._models[kind] = _WarmModel(
                    matrix, np.concatenate([np.zeros(len(self.wrenches)),
                                            np.full(extra, extra_lower)]),
                    np.concatenate([np.zeros(6), np.full(budget_rows, -np.inf)]),
                    np.concatenate([np.zeros(6), np.ones(budget_rows)]))
            except (AttributeError, TypeError):  # pragma: no cover - other scipy builds
                self.warm_start = False
                return None
        return self._models[kind]

    def _solve(self, extra_columns: list[NDArray], objectives: list[NDArray],
               extra_bounds: tuple[float | None, float | None]) -> list[NDArray]:
        """linprog: blocks max c_j . z_j s.t. W^T alpha_j + E_j z_j = 0, budget, alpha_j >= 0."""
        rows = len(self.wrenches)
        wt = sp.csr_matrix(self.wrenches.T)
        eq_blocks = [sp.hstack([wt, sp.csr_matrix(e)]) for e in extra_columns]
        ub_blocks = [sp.hstack([self.budget, sp.csr_matrix((self.budget.shape[0], e.shape[1]))])
                     for e in extra_columns]
        cost = np.concatenate([np.concatenate([np.zeros(rows), -c]) for c in objectives])
        bounds = []
        for e in extra_columns:
            bounds += [(0.0, None)] * rows + [extra_bounds] * e.shape[1]
        a_eq = sp.block_diag(eq_blocks, format="csr")
        a_ub = sp.block_diag(ub_blocks, format="csr")
        b_eq, b_ub = np.zeros(a_eq.shape[0]), np.ones(a_ub.shape[0])
        result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                         method="highs-ds", options=LP_OPTIONS)
        if result.status != 0:
            # Exact rescale: divide each equality row by its largest entry, then retry once.
            row_max = abs(a_eq).max(axis=1).toarray().ravel()
            a_eq = sp.diags(1.0 / np.where(row_max > 0, row_max, 1.0)) @ a_eq
            result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                             method="highs", options=LP_OPTIONS)
        if result.status != 0:
            self.failed = True
            return [np.full(e.shape[1], math.nan) for e in extra_columns]
        out, start = [], 0
        for e in extra_columns:
            out.append(result.x[start + rows:start + rows + e.shape[1]])
            start += rows + e.shape[1]
        return out

    def radial(self, directions: NDArray) -> NDArray[np.float64]:
        """s*(d) = max{s >= 0 : -s A d in P'} for each row d, scaled units, shape (j,)."""
        columns = [self.gravity_matrix @ d for d in directions]
        values = np.full(len(directions), math.nan)
        model = self._model("radial") if self.warm_start else None
        if model is not None:
            rows = len(self.wrenches)
            model.solver.changeColCost(rows, -1.0)
            for j, column in enumerate(columns):
                for i in range(6):
                    model.solver.changeCoeff(i, rows, float(column[i]))
                x = model.solve()
                if x is not None:
                    values[j] = x[rows]
        retry = np.flatnonzero(np.isnan(values))
        if retry.size:
            solved = self._solve([columns[j][:, None] for j in retry], [np.ones(1)] * retry.size,
                                 (0.0, None))
            values[retry] = [x[0] for x in solved]
        return values

    def support(self, normals: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Support values h(u) and maximisers f* of F_sec, shapes (j,) and (j, 3), scaled."""
        points = np.full((len(normals), 3), math.nan)
        model = self._model("support") if self.warm_start else None
        if model is not None:
            rows = len(self.wrenches)
            columns = np.arange(rows, rows + 3, dtype=np.int32)
            for j, u in enumerate(normals):
                model.solver.changeColsCost(3, columns, -np.asarray(u, dtype=float))
                x = model.solve()
                if x is not None:
                    points[j] = x[rows:]
        retry = np.flatnonzero(np.isnan(points[:, 0]))
        if retry.size:
            points[retry] = np.array(self._solve([-self.gravity_matrix] * retry.size,
                                                 [normals[j] for j in retry], (None, None)))
        return np.einsum("ij,ij->i", points, normals), points

    def inradius(self, seed_normals: NDArray,
                 inner_points: NDArray | None = None) -> tuple[float, str | None]:
        """rho_in(F_sec) in scaled units by the 3D inner/outer iteration (docs/metrics.md#lp-path).

        The inner polytope I = conv(support points) lies in F_sec, so rho_in(I) = min_k b_k is a
        lower bound; every queried unit u gives the upper bound h(u) >= rho_in. Each step queries
        the normal of the nearest facet of I and stops when the bracket closes to
        ``ZHENG_GAP_REL`` (relative).

        Args:
            seed_normals: Unit query directions for the first inner polytope, shape (j, 3).
            inner_points: Further known points of F_sec (e.g. radial points), shape (i, 3).

        Returns:
            (rho_in, flag): flag is None, ``"flat_section"``, ``"origin_not_interior"``,
            ``"lp_failed"`` or ``"not_converged"``.
        """
        values, vertices = self.support(seed_normals)
        upper = float(values.min())
        if inner_points is not None:
            vertices = np.vstack([vertices, inner_points])
        for _ in range(ZHENG_MAX_ITERATIONS):
            if self.failed:
                return math.nan, "lp_failed"
            # Dimension repair: axis maxima can be coplanar although F_sec is 3D.
            while (rank := affine_rank(vertices, rank_tol=1e-12)) < 3:
                centre = vertices.mean(axis=0)
                normal_set = np.linalg.svd(vertices - centre)[2][rank:]
                _, found = self.support(np.vstack([normal_set, -normal_set]))
                if self.failed:
                    return math.nan, "lp_failed"
                if np.all(np.abs((found - centre) @ normal_set.T) <= ZHENG_FLAT_TOL):
                    return 0.0, "flat_section"
                vertices = np.vstack([vertices, found])
            try:
                hull = ConvexHull(vertices)
            except QhullError:
                return math.nan, "not_converged"
            offsets = -hull.equations[:, 3]
            nearest = int(np.argmin(offsets))
            inner = float(offsets[nearest])
            if inner > 0.0 and upper - inner <= ZHENG_GAP_REL * inner:
                return inner, None
            value, point = self.support(hull.equations[nearest, :3][None, :])
            if self.failed:
                return math.nan, "lp_failed"
            if inner <= 0.0 and value[0] <= ZHENG_FLAT_TOL:
                return 0.0, "origin_not_interior"
            upper = min(upper, float(value[0]))
            if inner > 0.0 and upper - inner <= ZHENG_GAP_REL * inner:
                return inner, None
            vertices = np.vstack([vertices, point])
        return math.nan, "not_converged"


def _facet_section(hull: HullResult, gravity_matrix: NDArray, directions: NDArray,
                   tolerances: Tolerances) -> tuple[float, NDArray, tuple[str, ...]]:
    """rho_in(F_sec) and s*(d_j) [N] from the 6D facets, incl. the non-fc rules
    (docs/metrics.md#hull-path)."""
    normals, offsets = hull.facet_normals, hull.facet_offsets
    zeros = np.zeros(len(directions))
    if hull.status is HullStatus.ORIGIN_OUTSIDE:
        return 0.0, zeros, ("origin_outside",)
    relative = offsets / hull.scale
    # [A | -A d_j^T]: a row of normals times it gives gamma_k = A^T a_k and a_k . v_j
    # (v_j = -A d_j) at once. Row blocks keep the product on one BLAS thread and the
    # (block, j) ratios in cache (docs/metrics.md#speed); each block's minima are exact.
    section = np.hstack([gravity_matrix, -gravity_matrix @ directions.T])
    rho, radial, bounded = math.inf, np.full(len(directions), np.inf), False
    for start in range(0, len(normals), PRODUCT_BLOCK_ROWS):
        stop = start + PRODUCT_BLOCK_ROWS
        both = normals[start:stop] @ section
        gamma, along = both[:, :3], both[:, 3:]
        gamma_norm = np.sqrt(np.einsum("fi,fi->f", gamma, gamma))
        active = gamma_norm > tolerances.gamma_min
        if np.any(active & (relative[start:stop] <= tolerances.interior_tol)):
            return 0.0, zeros, ("origin_on_boundary",)
        block = offsets[start:stop]
        if active.any():
            bounded = True
            rho = min(rho, float(np.min(block[active] / gamma_norm[active])))
        ratios = np.full(along.shape, np.inf)              # facets that do not bound the ray
        np.divide(block[:, None], along, out=ratios, where=along > tolerances.gamma_min)
        np.minimum(radial, ratios.min(axis=0), out=radial)
    if not bounded:  # pragma: no cover - a bounded P always constrains its section
        return math.nan, zeros + math.nan, ("unbounded_section",)
    flags = ("origin_on_boundary",) if hull.status is HullStatus.ORIGIN_ON_BOUNDARY else ()
    return rho, radial, flags


def gravity_quality(
    space: WrenchSpace,
    *,
    com: ArrayLike,
    mass: float,
    hull: HullResult | None = None,
    directions: ArrayLike | None = None,
    gravity: float = STANDARD_GRAVITY,
    method: str = "auto",
    lp_warm_start: bool = True,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> GravityResult:
    """Q_sec and Q_dir, capped and uncapped (docs/metrics.md#gravity).

    Args:
        space: Wrench space (any budget; B3 always takes the LP path).
        com: Object centre of mass c [m], shape (3,), in the frame of the contacts.
        mass: Object mass m [kg], > 0.
        hull: :func:`~softgrasp.metrics.epsilon.hull_metrics` of ``space.wrenches``, to reuse its
            facets; computed here if None and needed.
        directions: Gravity directions, shape (j, 3); None = the Deserno 16
            (docs/metrics.md#directions).
        gravity: g [m/s^2].
        method: ``"auto"`` (facets when the 6D hull exists, else LPs), ``"hull"`` or ``"lp"``.
        lp_warm_start: Solve the LPs on warm-started HiGHS models (else cold ``linprog`` calls).
        tolerances: Shared tolerances.

    Returns:
        The :class:`GravityResult`. Q is 0 with a flag when the origin is outside or on the
        border of P (docs/metrics.md#hull-path) or F_sec is flat; NaN with ``"lp_failed"`` if
        an LP failed twice.

    Raises:
        InvalidInputError: for m <= 0, a bad COM, g <= 0, or an unknown method.
    """
    m = _check_mass(mass)
    if not (math.isfinite(gravity) and gravity > 0):
        raise InvalidInputError(f"gravity g must be finite and > 0 m/s^2, got {gravity}")
    c = np.asarray(com, dtype=float)
    if c.shape != (3,) or not np.isfinite(c).all():
        raise InvalidInputError(f"com must be a finite (3,) vector [m], got {com!r}")
    if method not in ("auto", "hull", "lp"):
        raise InvalidInputError(f"method must be 'auto', 'hull' or 'lp', got {method!r}")
    d, r_k = _directions_and_inradius(directions)
    weight = m * gravity
    length = check_torque_scale(space.torque_scale)
    if space.row_count == 0 or not np.abs(space.wrenches).max() > 0:
        zeros = np.zeros(len(d))
        return GravityResult(0.0, 0.0, 0.0, 0.0, zeros, "none", space.budget, ("no_wrenches",))
    a = gravity_map(c, space.reference_point, length)
    lever = float(np.abs(a[3:]).max())
    if not lever <= MAX_LEVER_RATIO:  # also NaN / inf
        raise InvalidInputError(
            f"the COM is {lever:.3g} torque scales from the torque reference point (max |c - p| "
            f"= {np.abs(c - space.reference_point).max():.3g} m, L = {length:.3g} m; at most "
            f"{MAX_LEVER_RATIO:g}): give the COM, the contacts and L of one object, in metres")
    use_hull = space.budget != "B3" and method != "lp"
    if use_hull and hull is None:
        hull = hull_metrics(space.wrenches, tolerances=tolerances)
    if use_hull and hull.has_facets and not hull.joggled:
        rho, radial, flags = _facet_section(hull, a, d, tolerances)
        method_used = "hull"
    else:
        if method == "hull" and space.budget != "B3":
            raise InvalidInputError(f"method='hull' needs a 6D hull, but it has status "
                                    f"{hull.status.value}")
        lp = SectionLP(space, a, warm_start=lp_warm_start)
        radial = lp.radial(d)
        flags = ()
        if np.any(radial <= ZHENG_FLAT_TOL):
            # A load direction that cannot be held at all puts 0 on the border of F_sec.
            rho, flags = 0.0, ("origin_not_interior",)
        else:
            # Seeds: the axis maxima plus the radial points -s*_j d_j, which are already known
            # points of F_sec (fewer LPs than also querying the support along every d_j).
            seeds = np.vstack([np.eye(3), -np.eye(3)])
            known = np.isfinite(radial)
            rho, flag = lp.inradius(seeds, inner_points=-radial[known, None] * d[known])
            flags = (flag,) if flag else ()
        if lp.failed:
            flags += ("lp_failed",)
        rho, radial = rho * lp.scale, radial * lp.scale
        method_used = "lp"
    # LP round-off can give -3e-17 for a load that cannot be held: clip at 0 (NaN stays NaN)
    radial = np.maximum(np.asarray(radial, dtype=float), 0.0)
    rho = max(float(rho), 0.0) if not math.isnan(rho) else math.nan
    radial.flags.writeable = False
    q_dir_uncapped = float(radial.min())
    return GravityResult(
        q_sec=min(rho, weight * r_k) if not math.isnan(rho) else math.nan,
        q_dir=min(q_dir_uncapped, weight) if not math.isnan(q_dir_uncapped) else math.nan,
        q_sec_uncapped=float(rho),
        q_dir_uncapped=q_dir_uncapped,
        radial_loads=radial,
        method=method_used,
        budget=space.budget,
        flags=flags,
    )


def rescaled_quality(
    result: GravityResult,
    factor: float,
    *,
    mass: float,
    budget: str | None = None,
    directions: ArrayLike | None = None,
    gravity: float = STANDARD_GRAVITY,
) -> GravityResult:
    """Q of the wrench space whose wrenches are ``factor`` times those of ``result``, exactly.

    F_sec and every radial function are homogeneous of degree 1 in the wrenches, so the
    uncapped values and the radial loads scale by ``factor``; only the caps (m g r_K, m g) are
    applied again. This gives the budgets that rescale B1 (BN = n B1, ``docs/metrics.md#budgets``)
    without a second hull or LP.

    Args:
        result: :func:`gravity_quality` of the unscaled wrench space.
        factor: The scale c > 0.
        mass: Object mass m [kg].
        budget: Budget of the scaled space (default: ``result.budget``).
        directions: The directions ``result`` was computed for (None = Deserno 16).
        gravity: g [m/s^2].
    """
    c = float(factor)
    if not (math.isfinite(c) and c > 0):
        raise InvalidInputError(f"scale factor must be finite and > 0, got {factor}")
    weight = _check_mass(mass) * gravity
    _, r_k = _directions_and_inradius(directions)
    rho, q_dir = c * result.q_sec_uncapped, c * result.q_dir_uncapped
    radial = c * result.radial_loads
    radial.flags.writeable = False
    return GravityResult(
        q_sec=min(rho, weight * r_k) if not math.isnan(rho) else math.nan,
        q_dir=min(q_dir, weight) if not math.isnan(q_dir) else math.nan,
        q_sec_uncapped=rho, q_dir_uncapped=q_dir, radial_loads=radial, method=result.method,
        budget=result.budget if budget is None else budget, flags=result.flags)


def projected_quality(
    space: WrenchSpace,
    *,
    mass: float,
    directions: ArrayLike | None = None,
    gravity: float = STANDARD_GRAVITY,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> tuple[float, float]:
    """Q_proj ablation (docs/metrics.md#gravity-section): inradius of the 3D force hull
    conv{f_ik}, capped.

    Ignores torques (and hence the COM). Only for the L1 budgets B0/B1/B2.

    Returns:
        (capped, uncapped) [N]: min(rho_in(pi_f P), m g r_K) and rho_in(pi_f P).
    """
    m = _check_mass(mass)
    if space.budget == "B3":
        raise InvalidInputError("projected_quality needs an L1 budget (B0, B1, B2), got 'B3'")
    _, r_k = _directions_and_inradius(directions)
    forces = space.forces
    if len(forces) < 4 or not np.abs(forces).max() > 0:
        return 0.0, 0.0
    sigma = float(np.abs(forces).max())
    scaled = forces / sigma
    if affine_rank(scaled, rank_tol=tolerances.rank_tol) < 3:
        return 0.0, 0.0
    try:
        offsets = -ConvexHull(scaled).equations[:, -1]
    except QhullError:
        return math.nan, math.nan
    smallest = float(offsets.min())
    rho = sigma * smallest if smallest > tolerances.interior_tol else 0.0
    return min(rho, m * gravity * r_k), rho
