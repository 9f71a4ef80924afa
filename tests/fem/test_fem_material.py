"""Material: validation, Lame parameters, the Stable Neo-Hookean re-parameterisation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from softgrasp.errors import InvalidMaterialError
from softgrasp.fem.material import Material


def test_defaults_are_the_papers_object():
    m = Material()
    assert (m.youngs_modulus, m.poisson_ratio, m.density) == (2e5, 0.3, 1000.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.density = 1.0  # type: ignore[misc]


def test_lame_parameters():
    lam, mu = Material(youngs_modulus=2e5, poisson_ratio=0.3).lame
    assert mu == pytest.approx(2e5 / 2.6, rel=1e-15)
    assert lam == pytest.approx(2e5 * 0.3 / (1.3 * 0.4), rel=1e-15)
    assert Material(poisson_ratio=0.0).lame[0] == 0.0
    assert Material().bulk_modulus == pytest.approx(2e5 / (3 * (1 - 0.6)), rel=1e-14)


@pytest.mark.parametrize("nu", [-0.9, -0.3, 0.0, 0.3, 0.45, 0.499])
def test_stable_neohookean_parameters_are_rest_stable_and_match_linear_elasticity(nu):
    m = Material(youngs_modulus=1e6, poisson_ratio=nu)
    lam, mu = m.lame
    lam_s, mu_s, alpha = m.stable_neohookean
    assert mu_s == pytest.approx(4 / 3 * mu, rel=1e-15)
    assert lam_s == pytest.approx(lam + 5 / 6 * mu, rel=1e-15)
    assert lam_s > 0
    # Rest stress P(I) = mu'(1 - 1/4) I + lam'(1 - alpha) I must vanish.
    assert 0.75 * mu_s + lam_s * (1 - alpha) == pytest.approx(0.0, abs=1e-9 * mu)
    # Tangent at F = I along dF: 3/4 mu'(|dF|^2 + tr dF^2) + (lam' - 5/8 mu')(tr dF)^2 must equal
    # mu(|dF|^2 + tr dF^2) + lam (tr dF)^2, checked here by central differences of Psi.
    rng = np.random.default_rng(0)
    d = rng.standard_normal((3, 3))

    def psi(t):
        f = np.eye(3) + t * d
        ic, j = float(np.sum(f * f)), float(np.linalg.det(f))
        return (0.5 * mu_s * (ic - 3) + 0.5 * lam_s * (j - alpha) ** 2
                - 0.5 * mu_s * math.log((ic + 1) / 4) - 0.5 * lam_s * (1 - alpha) ** 2)

    h = 1e-4
    second = (psi(h) - 2 * psi(0.0) + psi(-h)) / h**2
    linear = mu * (np.sum(d * d) + np.trace(d @ d)) + lam * np.trace(d) ** 2
    assert psi(0.0) == pytest.approx(0.0, abs=1e-9 * mu)
    assert second == pytest.approx(linear, rel=1e-6)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("youngs_modulus", 0.0),
        ("youngs_modulus", -1e5),
        ("youngs_modulus", math.nan),
        ("youngs_modulus", math.inf),
        ("poisson_ratio", 0.5),
        ("poisson_ratio", 0.7),
        ("poisson_ratio", -1.0),
        ("poisson_ratio", math.nan),
        ("density", 0.0),
        ("density", -1000.0),
        ("density", math.inf),
        ("density", "heavy"),
    ],
)
def test_invalid_parameters_raise_with_the_value(field, value):
    with pytest.raises(InvalidMaterialError, match=field) as info:
        Material(**{field: value})
    assert repr(value) in str(info.value) or str(value) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_values_are_stored_as_float():
    m = Material(youngs_modulus=100000, poisson_ratio=0, density=1200)
    assert isinstance(m.youngs_modulus, float) and isinstance(m.poisson_ratio, float)
    assert m == Material(1e5, 0.0, 1200.0)
