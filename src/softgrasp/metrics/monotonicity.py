"""Monotonicity and rank correlations of metrics (``docs/metrics.md#monotonicity``).

Mon_CH = |n+ - n-| / (n - 1) (Coble & Hines 2009) with a tie tolerance tau, its signed and
tie-free variants, an optional moving-mean smoothing and a multi-lag variant; Spearman rho and
Kendall tau_b with seeded bootstrap confidence intervals; Kendall's tau for a right-censored
ground truth (:func:`censored_kendall`); and the two protocols P1 (per grasp, over the squeeze)
and P2 (across grasps, sorted by ground truth).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from softgrasp.errors import InvalidInputError

TIE_POLICIES = ("strict", "nonzero")
"""``"strict"``: ties count in the denominator n - 1 (Mon_CH); ``"nonzero"``: n+ + n- instead."""


def _finite_vector(name: str, values: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1:
        raise InvalidInputError(f"{name} must be 1-D, got shape {array.shape}")
    if not np.isfinite(array).all():
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise InvalidInputError(f"{name} must be finite; entry {bad} is {array[bad]}")
    return array


def _sorted_smoothed(y: ArrayLike, key: ArrayLike | None, window: int) -> NDArray[np.float64]:
    values = _finite_vector("y", y)
    if key is not None:
        keys = _finite_vector("key", key)
        if keys.shape != values.shape:
            raise InvalidInputError(
                f"key must have the shape of y {values.shape}, got {keys.shape}")
        values = values[np.argsort(keys, kind="stable")]       # ties keep time order
    if int(window) != window or window < 1:
        raise InvalidInputError(f"window must be an integer >= 1, got {window}")
    if window > 1:
        values = np.convolve(values, np.ones(int(window)) / window, mode="valid")
    return values


def monotonicity(
    y: ArrayLike,
    key: ArrayLike | None = None,
    *,
    tau: float | None = None,
    window: int = 1,
    signed: bool = False,
    ties: str = "strict",
    multi_lag: bool = False,
) -> float:
    """Sign-count monotonicity of a sequence (docs/metrics.md#monotonicity).

    Args:
        y: Values, shape (n,), finite.
        key: Sort key (e.g. time or grip force), shape (n,); stable sort, so ties keep the given
            (time) order. None = the given order.
        tau: Differences with |dy| <= tau are ties; None = 1e-9 * max|y| (after smoothing).
        window: Moving-mean window applied after sorting (``"valid"`` mode: n - window + 1 values).
        signed: Return (n+ - n-)/... in [-1, 1] instead of its absolute value.
        ties: ``"strict"`` (denominator n - 1, Mon_CH) or ``"nonzero"`` (denominator n+ + n-,
            0 when that is 0).
        multi_lag: The weighted multi-lag variant: mean over i of
            |sum_{k>i} (k - i) sgn(y_k - y_i)| / sum_{k>i} (k - i) (signed: without |.|).
            ``ties`` does not apply to it.

    Returns:
        The score; NaN for fewer than 2 (smoothed) values.

    Raises:
        InvalidInputError: on NaN/inf, mismatched key, bad window, tau < 0 or an unknown policy.
    """
    if ties not in TIE_POLICIES:
        raise InvalidInputError(f"ties must be one of {TIE_POLICIES}, got {ties!r}")
    values = _sorted_smoothed(y, key, window)
    n = len(values)
    if n < 2:
        return math.nan
    if tau is None:
        tau = 1e-9 * float(np.abs(values).max())
    elif not (math.isfinite(tau) and tau >= 0):
        raise InvalidInputError(f"tau must be finite and >= 0, got {tau}")
    if multi_lag:
        diff = values[None, :] - values[:, None]                     # y_k - y_i
        lag = np.arange(n)[None, :] - np.arange(n)[:, None]          # k - i
        sign = np.where(np.abs(diff) <= tau, 0.0, np.sign(diff)) * (lag > 0)
        weight = np.maximum(lag, 0)
        totals = (weight * sign).sum(axis=1)[:-1] / weight.sum(axis=1)[:-1]
        return float(np.mean(totals if signed else np.abs(totals)))
    steps = np.diff(values)
    increasing = int(np.count_nonzero(steps > tau))
    decreasing = int(np.count_nonzero(steps < -tau))
    if ties == "strict":
        score = (increasing - decreasing) / (n - 1)
    else:
        moving = increasing + decreasing
        score = (increasing - decreasing) / moving if moving else 0.0
    return float(score if signed else abs(score))


@dataclass(frozen=True)
class RankCorrelations:
    """Spearman rho and Kendall tau_b with percentile bootstrap confidence intervals.

    Attributes:
        spearman: Spearman rho (NaN if either input is constant).
        kendall: Kendall tau_b (handles ties).
        spearman_ci: (low, high) bootstrap interval of rho.
        kendall_ci: (low, high) bootstrap interval of tau_b.
        sample_count: n.
        bootstrap: Number of bootstrap resamples (0 = no intervals, NaN bounds).
        confidence: Interval level, e.g. 0.95.
    """

    spearman: float
    kendall: float
    spearman_ci: tuple[float, float]
    kendall_ci: tuple[float, float]
    sample_count: int
    bootstrap: int
    confidence: float


def _spearman_rows(x: NDArray, y: NDArray) -> NDArray:
    """Spearman rho of each row pair, shape (b,); NaN for a constant row."""
    rx = stats.rankdata(x, axis=1) - (x.shape[1] + 1) / 2
    ry = stats.rankdata(y, axis=1) - (y.shape[1] + 1) / 2
    denominator = np.sqrt((rx * rx).sum(axis=1) * (ry * ry).sum(axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denominator > 0, (rx * ry).sum(axis=1) / denominator, np.nan)


def _kendall_rows(x: NDArray, y: NDArray) -> NDArray:
    """Kendall tau_b of each row pair, shape (b,); NaN for a constant row."""
    n = x.shape[1]
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    sx = np.sign(x[:, None, :] - x[:, :, None])[:, upper]
    sy = np.sign(y[:, None, :] - y[:, :, None])[:, upper]
    concordance = (sx * sy).sum(axis=1)
    denominator = np.sqrt(np.count_nonzero(sx, axis=1) * np.count_nonzero(sy, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denominator > 0, concordance / denominator, np.nan)


def rank_correlations(
    metric: ArrayLike,
    ground_truth: ArrayLike,
    *,
    bootstrap: int = 1000,
    seed: int = 0,
    confidence: float = 0.95,
) -> RankCorrelations:
    """Spearman rho and Kendall tau_b between a metric and ground truth, with bootstrap CIs.

    Resamples pairs with replacement (``numpy.random.default_rng(seed)``) and takes percentile
    intervals, ignoring resamples in which either side is constant.

    Args:
        metric: One value per grasp, shape (n,).
        ground_truth: Ground-truth stability per grasp (higher = better), shape (n,).
        bootstrap: Number of resamples (0 = none).
        seed: Seed of the resampling.
        confidence: Interval level in (0, 1).

    Raises:
        InvalidInputError: on NaN/inf, mismatched shapes, n < 2 or a bad confidence.
    """
    x = _finite_vector("metric", metric)
    y = _finite_vector("ground_truth", ground_truth)
    if x.shape != y.shape or len(x) < 2:
        raise InvalidInputError(
            f"metric and ground_truth need the same length >= 2, got {x.shape} and {y.shape}")
    if not 0 < confidence < 1:
        raise InvalidInputError(f"confidence must be in (0, 1), got {confidence}")
    spearman = float(_spearman_rows(x[None], y[None])[0])
    kendall = float(_kendall_rows(x[None], y[None])[0])
    nan_ci = (math.nan, math.nan)
    if bootstrap <= 0:
        return RankCorrelations(spearman, kendall, nan_ci, nan_ci, len(x), 0, confidence)
    rng = np.random.default_rng(seed)
    index = rng.integers(0, len(x), size=(int(bootstrap), len(x)))
    chunk = max(1, 2_000_000 // max(1, len(x) ** 2))           # bound the (b, n, n) temporaries
    rho, tau_b = [], []
    for start in range(0, len(index), chunk):
        rows = index[start:start + chunk]
        rho.append(_spearman_rows(x[rows], y[rows]))
        tau_b.append(_kendall_rows(x[rows], y[rows]))
    return RankCorrelations(spearman, kendall,
                            _percentile_interval(np.concatenate(rho), confidence),
                            _percentile_interval(np.concatenate(tau_b), confidence), len(x),
                            int(bootstrap), confidence)


def _percentile_interval(samples: NDArray, confidence: float) -> tuple[float, float]:
    """Central percentile interval of the finite bootstrap samples; NaN bounds if none."""
    samples = samples[np.isfinite(samples)]
    if samples.size == 0:
        return math.nan, math.nan
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(samples, [tail, 100 - tail])
    return float(low), float(high)


@dataclass(frozen=True)
class PairedDifference:
    """Mean over groups of Spearman(a, y) minus the same mean for b, with a bootstrap interval.

    Attributes:
        difference: mean_g rho(a_g, y_g) - mean_g rho(b_g, y_g), each mean over the groups
            where that rho is defined (NaN if none).
        ci: (low, high) percentile interval over resamples of the grasps within every group,
            the same resample for a and b (NaN bounds without resamples).
        groups: Groups where both correlations are defined (two grasps or more, neither
            side constant).
        bootstrap: Number of resamples (0 = no interval).
        confidence: Interval level, e.g. 0.95.
    """

    difference: float
    ci: tuple[float, float]
    groups: int
    bootstrap: int
    confidence: float


def paired_spearman_difference(
    groups: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike]],
    *,
    bootstrap: int = 1000,
    seed: int = 0,
    confidence: float = 0.95,
) -> PairedDifference:
    """Whether metric a ranks grasps better than metric b, with its uncertainty.

    Both metrics are scored on the same grasps, so their Spearman correlations with the ground
    truth are correlated; resampling the grasps of every group (object) with replacement, once
    for both, gives the interval of the difference of the means over groups (a percentile
    bootstrap, ``numpy.random.default_rng(seed)``; resamples in which a mean is undefined are
    left out). Rows where a, b or y is not finite are dropped first.

    Args:
        groups: name -> (a, b, y), three arrays of one value per grasp, shape (n,).
        bootstrap: Number of resamples (0 = none).
        seed: Seed of the resampling.
        confidence: Interval level in (0, 1).

    Raises:
        InvalidInputError: on mismatched shapes or a bad confidence.
    """
    if not 0 < confidence < 1:
        raise InvalidInputError(f"confidence must be in (0, 1), got {confidence}")
    data = []
    for name, (a, b, y) in groups.items():
        a, b, y = (np.asarray(v, dtype=float).ravel() for v in (a, b, y))
        if not a.shape == b.shape == y.shape:
            raise InvalidInputError(f"group {name!r}: a, b and y need the same length, got "
                                    f"{a.shape}, {b.shape} and {y.shape}")
        keep = np.isfinite(a) & np.isfinite(b) & np.isfinite(y)
        if keep.sum() >= 2:
            data.append((a[keep], b[keep], y[keep]))

    def means(rho_a: NDArray, rho_b: NDArray) -> NDArray:
        # (groups, samples) -> the difference of the means over the defined groups, (samples,)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN column: no mean
            return np.nanmean(rho_a, axis=0) - np.nanmean(rho_b, axis=0)

    nan_ci = (math.nan, math.nan)
    if not data:
        return PairedDifference(math.nan, nan_ci, 0, max(0, int(bootstrap)), confidence)
    point_a = np.array([_spearman_rows(a[None], y[None]) for a, _, y in data])
    point_b = np.array([_spearman_rows(b[None], y[None]) for _, b, y in data])
    point = means(point_a, point_b)[0]
    defined = int(np.sum(np.isfinite(point_a) & np.isfinite(point_b)))
    if bootstrap <= 0:
        return PairedDifference(float(point), nan_ci, defined, 0, confidence)
    rng = np.random.default_rng(seed)
    rho_a, rho_b = [], []
    for a, b, y in data:
        index = rng.integers(0, len(y), size=(int(bootstrap), len(y)))
        rho_a.append(_spearman_rows(a[index], y[index]))
        rho_b.append(_spearman_rows(b[index], y[index]))
    ci = _percentile_interval(means(np.array(rho_a), np.array(rho_b)), confidence)
    return PairedDifference(float(point), ci, defined, int(bootstrap), confidence)


def _censored_kendall_rows(x: NDArray, y: NDArray, censored: NDArray) -> NDArray:
    """:func:`censored_kendall` of each row triple, shape (b,); NaN without usable pairs."""
    n = x.shape[1]
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    sx = np.sign(x[:, None, :] - x[:, :, None])[:, upper]     # sign(x_j - x_i), i < j
    dy = (y[:, None, :] - y[:, :, None])[:, upper]            # y_j - y_i
    ci = np.broadcast_to(censored[:, :, None], (len(x), n, n))[:, upper]
    cj = np.broadcast_to(censored[:, None, :], (len(x), n, n))[:, upper]
    # The order of a pair is known when the smaller observed value is exact; an exact value
    # equal to a censored one is below it (censored values are strict lower bounds).
    sy = np.where(dy > 0, np.where(ci, 0.0, 1.0), np.where(dy < 0, np.where(cj, 0.0, -1.0),
                  np.where(ci == cj, 0.0, np.where(ci, -1.0, 1.0))))
    concordance = (sx * sy).sum(axis=1)
    denominator = np.sqrt(np.count_nonzero(sx, axis=1).astype(float)
                          * np.count_nonzero(sy, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denominator > 0, concordance / denominator, np.nan)


def censored_kendall(metric: ArrayLike, ground_truth: ArrayLike, censored: ArrayLike, *,
                     bootstrap: int = 1000, seed: int = 0, confidence: float = 0.95
                     ) -> tuple[float, tuple[float, float]]:
    """Kendall's tau between a metric and a right-censored ground truth, with a bootstrap CI.

    A censored value is only a lower bound of the true one (a shake direction that held at the
    cap failed somewhere above it). A pair's order is known when the smaller observed value is
    exact (or an exact value equals a censored one, which lies above it); a pair whose order is
    unknown counts as a tie of the ground truth (Brown, Hollander & Korwar 1974; Oakes 1982).
    The score is sum a_ij b_ij / sqrt(sum a_ij^2 sum b_ij^2) over all pairs, with a = sign of
    the metric difference and b that of the known ground-truth order (0 when unknown or tied);
    without censoring it is Kendall's tau_b.

    Args:
        metric: One value per grasp, shape (n,).
        ground_truth: Observed ground truth (the cap for a censored value), shape (n,).
        censored: Whether each ground-truth value is censored, shape (n,).
        bootstrap: Resamples of the percentile interval (0 = none).
        seed: Seed of the resampling.
        confidence: Interval level in (0, 1).

    Returns:
        tau (NaN without usable pairs) and its (low, high) interval.

    Raises:
        InvalidInputError: on NaN/inf, mismatched shapes, n < 2 or a bad confidence.
    """
    x = _finite_vector("metric", metric)
    y = _finite_vector("ground_truth", ground_truth)
    flags = np.asarray(censored, dtype=bool)
    if x.shape != y.shape or flags.shape != x.shape or len(x) < 2:
        raise InvalidInputError(f"metric, ground_truth and censored need the same length >= 2, "
                                f"got {x.shape}, {y.shape} and {flags.shape}")
    if not 0 < confidence < 1:
        raise InvalidInputError(f"confidence must be in (0, 1), got {confidence}")
    tau = float(_censored_kendall_rows(x[None], y[None], flags[None])[0])
    if bootstrap <= 0:
        return tau, (math.nan, math.nan)
    index = np.random.default_rng(seed).integers(0, len(x), size=(int(bootstrap), len(x)))
    chunk = max(1, 2_000_000 // max(1, len(x) ** 2))
    samples = np.concatenate([_censored_kendall_rows(x[rows], y[rows], flags[rows])
                              for rows in np.array_split(index, max(1, len(index) // chunk))])
    return tau, _percentile_interval(samples, confidence)


@dataclass(frozen=True)
class ProtocolP1Result:
    """Protocol P1: monotonicity of each grasp's metric over its squeeze
    (docs/metrics.md#monotonicity).

    Attributes:
        per_object: Mean over grasps of each object's monotonicity.
        mean: Mean over objects of ``per_object`` (NaN-free objects only).
        per_grasp: Each object's per-grasp scores.
    """

    per_object: Mapping[str, float]
    mean: float
    per_grasp: Mapping[str, tuple[float, ...]]


def finite_mean(values: Iterable[float]) -> float:
    """Mean of the finite values (objects whose score is undefined are left out); NaN if none."""
    kept = [v for v in values if math.isfinite(v)]
    return float(np.mean(kept)) if kept else math.nan


def protocol_p1(
    curves: Mapping[str, Sequence[ArrayLike]],
    keys: Mapping[str, Sequence[ArrayLike]] | None = None,
    **options,
) -> ProtocolP1Result:
    """P1: per grasp, y = Q_g(t) over the squeeze, keyed by t (or F(t)); mean per object, then over
    objects.

    Args:
        curves: Object name -> one metric curve per grasp (each shape (n_g,)).
        keys: Same structure with the sort keys; None = the given (time) order.
        **options: Keyword options of :func:`monotonicity` (``tau``, ``window``, ``signed``,
            ``ties``, ``multi_lag``). Always state them with the result.
    """
    per_grasp, per_object = {}, {}
    for name, grasp_curves in curves.items():
        grasp_keys = keys[name] if keys is not None else [None] * len(grasp_curves)
        scores = tuple(monotonicity(y, k, **options) for y, k in zip(grasp_curves, grasp_keys,
                                                                       strict=True))
        per_grasp[name] = scores
        per_object[name] = float(np.nanmean(scores)) if np.isfinite(scores).any() else math.nan
    return ProtocolP1Result(per_object, finite_mean(per_object.values()), per_grasp)


@dataclass(frozen=True)
class ProtocolP2Object:
    """P2 scores of one object.

    Attributes:
        mon_signed: Signed monotonicity Mon_s of the metric sorted by ascending ground truth.
        mon_ch: Mon_CH of the same sequence.
        correlations: Spearman / Kendall with bootstrap CIs over the grasps.
    """

    mon_signed: float
    mon_ch: float
    correlations: RankCorrelations


@dataclass(frozen=True)
class ProtocolP2Result:
    """Protocol P2 over objects (docs/metrics.md#monotonicity).

    Attributes:
        per_object: Object name -> :class:`ProtocolP2Object`.
        mean_mon_signed: Mean Mon_s over objects.
        mean_mon_ch: Mean Mon_CH over objects.
        mean_spearman: Mean Spearman rho over objects (finite values only).
        mean_kendall: Mean Kendall tau_b over objects (finite values only).
    """

    per_object: Mapping[str, ProtocolP2Object]
    mean_mon_signed: float
    mean_mon_ch: float
    mean_spearman: float
    mean_kendall: float


def _sorted_by_ground_truth(metric: NDArray, truth: NDArray, gs_ties: str) -> NDArray:
    if gs_ties == "id":
        return metric[np.argsort(truth, kind="stable")]
    levels, inverse = np.unique(truth, return_inverse=True)     # ascending ground truth
    return np.bincount(inverse, weights=metric) / np.bincount(inverse)


def protocol_p2(
    metric: Mapping[str, ArrayLike],
    ground_truth: Mapping[str, ArrayLike],
    *,
    gs_ties: str = "average",
    tau: float | None = None,
    window: int = 1,
    bootstrap: int = 1000,
    seed: int = 0,
) -> ProtocolP2Result:
    """P2: one scalar per grasp (e.g. the metric when the grip force reaches the target), sorted
    by ascending ground-truth stability GS; Mon_s and Mon_CH per object plus Spearman / Kendall with
    bootstrap CIs; then means over objects.

    Args:
        metric: Object name -> metric per grasp, shape (grasp_count,).
        ground_truth: Object name -> GS per grasp (higher = more stable), same shapes.
        gs_ties: ``"average"`` (average the metric over grasps with equal GS) or ``"id"``
            (keep grasp-id order within ties).
        tau: Tie tolerance of :func:`monotonicity`.
        window: Smoothing window of :func:`monotonicity`.
        bootstrap: Bootstrap resamples of :func:`rank_correlations`.
        seed: Bootstrap seed (the same for every object).

    Raises:
        InvalidInputError: on mismatched objects or shapes, NaN, or an unknown ``gs_ties``.
    """
    if gs_ties not in ("average", "id"):
        raise InvalidInputError(f"gs_ties must be 'average' or 'id', got {gs_ties!r}")
    if set(metric) != set(ground_truth):
        raise InvalidInputError(
            f"metric and ground_truth must name the same objects, got {sorted(metric)} and "
            f"{sorted(ground_truth)}")
    per_object = {}
    for name in metric:
        values = _finite_vector(f"metric[{name!r}]", metric[name])
        truth = _finite_vector(f"ground_truth[{name!r}]", ground_truth[name])
        if values.shape != truth.shape:
            raise InvalidInputError(f"metric[{name!r}] has shape {values.shape} but "
                                    f"ground_truth[{name!r}] has {truth.shape}")
        ordered = _sorted_by_ground_truth(values, truth, gs_ties)
        per_object[name] = ProtocolP2Object(
            mon_signed=monotonicity(ordered, tau=tau, window=window, signed=True),
            mon_ch=monotonicity(ordered, tau=tau, window=window),
            correlations=rank_correlations(values, truth, bootstrap=bootstrap, seed=seed))

    results = list(per_object.values())
    return ProtocolP2Result(
        per_object=per_object,
        mean_mon_signed=finite_mean([r.mon_signed for r in results]),
        mean_mon_ch=finite_mean([r.mon_ch for r in results]),
        mean_spearman=finite_mean([r.correlations.spearman for r in results]),
        mean_kendall=finite_mean([r.correlations.kendall for r in results]))
