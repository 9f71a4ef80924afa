"""Monotonicity, rank correlations and the protocols P1/P2 (``docs/metrics.md#monotonicity``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from softgrasp.errors import InvalidInputError
from softgrasp.metrics import monotonicity, protocol_p1, protocol_p2, rank_correlations


def test_sensitivity_to_noise_and_smoothing():
    rng = np.random.default_rng(0)
    n = 1000
    trend = np.linspace(0, 1, n)
    assert monotonicity(trend) == 1.0
    noisy = trend + 0.01 * rng.normal(size=n)                       # 1 % noise
    assert monotonicity(noisy) < 0.1                               # spec: 0.035
    assert monotonicity(noisy, window=10) > monotonicity(noisy) + 0.3   # spec: 0.54 with w = 10
    assert stats.spearmanr(noisy, trend).statistic > 0.99


def test_plateau_row_of_the_sensitivity_table():
    n = 999
    y = np.concatenate([np.linspace(0, 1, n // 3), np.ones(n - n // 3)])
    assert monotonicity(y) == pytest.approx(1 / 3, abs=1e-3)
    assert monotonicity(y, ties="nonzero") == 1.0
    kendall = rank_correlations(y, np.arange(n, dtype=float), bootstrap=0).kendall
    assert kendall == pytest.approx(0.745, abs=2e-3)


def test_tau_absorbs_solver_noise():
    y = np.array([1.0, 2.0, 2.0 + 1e-12, 2.0 + 2e-12, 3.0])
    assert monotonicity(y) == 0.5                                  # default tau = 1e-9 max|y|
    assert monotonicity(y, tau=0.0) == 1.0


def test_key_sorting_is_stable():
    y = [5.0, 1.0, 2.0, 0.0]
    # Key ties keep the given (time) order: [1, 5, 2, 0].
    assert monotonicity(y, key=[1, 0, 1, 1], signed=True) == pytest.approx(-1 / 3)
    assert monotonicity(y, key=[3, 1, 2, 0], signed=True) == 1.0


def test_multi_lag_variant():
    assert monotonicity(np.arange(6.0), multi_lag=True) == 1.0
    assert monotonicity(-np.arange(6.0), multi_lag=True, signed=True) == -1.0
    y = [0.0, 2.0, 1.0]
    # i = 0: (1*1 + 2*1)/3 = 1; i = 1: (1*-1)/1 -> |-1| = 1; mean = 1, signed (1 - 1)/2 = 0.
    assert monotonicity(y, multi_lag=True) == 1.0
    assert monotonicity(y, multi_lag=True, signed=True) == 0.0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"ties": "loose"}, "ties"), ({"window": 0}, "window"), ({"tau": -1.0}, "tau"),
])
def test_bad_options_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        monotonicity([1.0, 2.0, 3.0], **kwargs)


def test_nan_input_raises():
    with pytest.raises(InvalidInputError, match="entry 1"):
        monotonicity([1.0, math.nan, 2.0])


@pytest.mark.parametrize("seed", [0, 1])
def test_rank_correlations_match_scipy_with_ties(seed):
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 6, 40).astype(float)
    y = x + rng.integers(0, 4, 40)
    result = rank_correlations(x, y, bootstrap=200, seed=seed)
    assert result.spearman == pytest.approx(stats.spearmanr(x, y).statistic, rel=1e-12)
    assert result.kendall == pytest.approx(stats.kendalltau(x, y).statistic, rel=1e-12)
    assert result.spearman_ci[0] <= result.spearman <= result.spearman_ci[1]
    assert result.kendall_ci[0] <= result.kendall <= result.kendall_ci[1]
    assert result.spearman_ci[1] - result.spearman_ci[0] > 0.01


def test_bootstrap_is_seeded():
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=30), rng.normal(size=30)
    a = rank_correlations(x, y, seed=3)
    assert a == rank_correlations(x, y, seed=3)
    assert a.spearman_ci != rank_correlations(x, y, seed=4).spearman_ci
    assert a.bootstrap == 1000 and a.confidence == 0.95


def test_rank_correlations_validate():
    with pytest.raises(InvalidInputError, match="same length"):
        rank_correlations([1.0, 2.0], [1.0, 2.0, 3.0])


def test_protocol_p1():
    curves = {"cube": [np.arange(5.0), np.array([0, 1, 0, 1, 0.0])],
              "ball": [np.array([0.0, 1.0, 3.0, 2.0])]}
    result = protocol_p1(curves)
    assert result.per_grasp["cube"] == (1.0, 0.0)
    assert result.per_object == {"cube": 0.5, "ball": pytest.approx(1 / 3)}
    assert result.mean == pytest.approx((0.5 + 1 / 3) / 2)
    keyed = protocol_p1({"ball": [np.array([3.0, 2.0, 1.0])]}, keys={"ball": [[3, 2, 1]]})
    assert keyed.mean == 1.0


def test_protocol_p2():
    metric = {"cube": np.array([30.0, 10.0, 25.0, 20.0]), "ball": np.array([1.0, 3.0, 2.0])}
    truth = {"cube": np.array([3.0, 1.0, 2.0, 2.0]), "ball": np.array([1.0, 2.0, 3.0])}
    result = protocol_p2(metric, truth, bootstrap=100)
    cube = result.per_object["cube"]
    # Sorted by GS with the tie averaged: [10, 22.5, 30] -> Mon_s = 1.
    assert cube.mon_signed == 1.0 and cube.mon_ch == 1.0
    ball = result.per_object["ball"]                                # [1, 3, 2]
    assert ball.mon_signed == 0.0
    assert result.mean_mon_signed == 0.5
    assert result.mean_spearman == pytest.approx(
        (stats.spearmanr(metric["cube"], truth["cube"]).statistic + 0.5) / 2)
    by_id = protocol_p2(metric, truth, gs_ties="id", bootstrap=0)
    assert by_id.per_object["cube"].mon_signed == pytest.approx(1 / 3)   # [10, 25, 20, 30]
    with pytest.raises(InvalidInputError, match="same objects"):
        protocol_p2(metric, {"cube": truth["cube"]})


def test_censored_kendall_is_tau_b_without_censoring_and_hides_unknown_orders():
    from scipy.stats import kendalltau

    from softgrasp.metrics.monotonicity import censored_kendall

    rng = np.random.default_rng(3)
    x, y = rng.normal(size=12), rng.integers(0, 5, size=12).astype(float)  # ties in y
    tau, _ = censored_kendall(x, y, np.zeros(12, bool), bootstrap=0)
    assert tau == pytest.approx(kendalltau(x, y).statistic, abs=1e-12)
    # Pairs by hand (metric increasing): (5c, 6) hidden -> tie; (5c, 1) and (6, 1) discordant.
    tau, _ = censored_kendall([1, 2, 3], [5, 6, 1], [True, False, False], bootstrap=0)
    assert tau == pytest.approx(-2 / np.sqrt(3 * 2))
    # Observed as values the first pair would count as concordant.
    assert kendalltau([1, 2, 3], [5, 6, 1]).statistic == pytest.approx(-1 / 3)
    # An exact value equal to a censored one lies below it.
    tau, _ = censored_kendall([1, 2], [5, 5], [False, True], bootstrap=0)
    assert tau == 1.0
    tau, (low, high) = censored_kendall(x, y, y >= 4, bootstrap=200, seed=1)
    assert low <= tau <= high
    with pytest.raises(InvalidInputError):
        censored_kendall([1, 2], [1, 2], [True], bootstrap=0)


def test_paired_spearman_difference_against_scipy_and_its_symmetries():
    from softgrasp.metrics.monotonicity import paired_spearman_difference

    rng = np.random.default_rng(3)
    groups = {}
    for name, n in (("a", 30), ("b", 12), ("c", 45)):
        y = rng.normal(size=n)
        groups[name] = (y + rng.normal(scale=0.5, size=n), y + rng.normal(scale=2.0, size=n), y)
    result = paired_spearman_difference(groups, bootstrap=400, seed=1)
    expected = (np.mean([stats.spearmanr(a, y).statistic for a, _, y in groups.values()])
                - np.mean([stats.spearmanr(b, y).statistic for _, b, y in groups.values()]))
    assert result.difference == pytest.approx(expected, abs=1e-12)
    assert result.groups == 3 and result.ci[0] < result.difference < result.ci[1]
    assert result.ci[0] > 0  # the less noisy metric ranks better, clearly
    swapped = paired_spearman_difference({k: (b, a, y) for k, (a, b, y) in groups.items()},
                                         bootstrap=400, seed=1)
    assert swapped.difference == pytest.approx(-result.difference, abs=1e-12)
    assert swapped.ci == pytest.approx((-result.ci[1], -result.ci[0]), abs=1e-12)
    same = paired_spearman_difference({k: (a, a, y) for k, (a, _, y) in groups.items()},
                                      bootstrap=100)
    assert same.difference == 0 and same.ci == (0.0, 0.0)
    # A perfect and a reversed metric: 2 everywhere, resamples included.
    exact = paired_spearman_difference({"g": (np.arange(8.0), -np.arange(8.0), np.arange(8.0))},
                                       bootstrap=200)
    assert exact.difference == pytest.approx(2) and exact.ci == pytest.approx((2, 2))


def test_paired_spearman_difference_skips_what_is_undefined():
    from softgrasp.metrics.monotonicity import paired_spearman_difference

    y = np.array([1.0, 2.0, 3.0, 4.0])
    groups = {"constant truth": (y, y, np.zeros(4)),          # rho undefined for both: left out
              "one grasp left": (np.array([1.0, np.nan]), np.ones(2), np.ones(2)),
              "kept": (y, -y, y)}
    result = paired_spearman_difference(groups, bootstrap=0)
    assert result.groups == 1 and result.difference == pytest.approx(2)
    assert math.isnan(result.ci[0]) and math.isnan(result.ci[1])
    assert math.isnan(paired_spearman_difference({}, bootstrap=10).difference)
    with pytest.raises(InvalidInputError, match="same length"):
        paired_spearman_difference({"g": (y, y[:3], y)})
    with pytest.raises(InvalidInputError, match="confidence"):
        paired_spearman_difference({"g": (y, y, y)}, confidence=1.5)
