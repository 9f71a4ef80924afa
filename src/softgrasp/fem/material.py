"""Isotropic elastic material: Young's modulus, Poisson ratio, density.

The elastic energy is Stable Neo-Hookean (Smith, de Goes and Kim 2018, "Stable Neo-Hookean Flesh
Simulation", eq. 14 with the log term),

    Psi(F) = mu'/2 (I_C - 3) + lambda'/2 (J - alpha)^2 - mu'/2 log((I_C + 1) / 4) - Psi_0,

with I_C = |F|_F^2, J = det F and the constant Psi_0 = lambda'/2 (1 - alpha)^2 that makes the
rest energy zero. The rest state is stress-free when alpha = 1 + 3 mu' / (4 lambda'), and the
small-strain tangent equals linear elasticity with Lame parameters (lambda, mu) exactly when

    mu' = 4/3 mu,    lambda' = lambda + 5/6 mu

(expand Psi to second order about F = I: the tangent is
3/4 mu' (|dF|^2 + tr dF^2) + (lambda' - 5/8 mu') (tr dF)^2, which must equal
mu (|dF|^2 + tr dF^2) + lambda (tr dF)^2). ``tests/fem`` checks this numerically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from softgrasp.constants import DENSITY, POISSON_RATIO, YOUNGS_MODULUS
from softgrasp.errors import InvalidMaterialError

__all__ = ["Material"]


@dataclass(frozen=True)
class Material:
    """Homogeneous isotropic material; defaults are the paper's soft object.

    Attributes:
        youngs_modulus: Young's modulus E [Pa], finite and > 0.
        poisson_ratio: Poisson ratio nu [-], in (-1, 0.5).
        density: Mass density rho [kg/m^3], finite and > 0.

    Raises:
        InvalidMaterialError: when a parameter is out of range (the message names the value).
    """

    youngs_modulus: float = YOUNGS_MODULUS
    poisson_ratio: float = POISSON_RATIO
    density: float = DENSITY

    def __post_init__(self) -> None:
        for name in ("youngs_modulus", "poisson_ratio", "density"):
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, float(value))
            except (TypeError, ValueError):
                raise InvalidMaterialError(
                    f"Material.{name} must be a real number, got {value!r}"
                ) from None
        e, nu, rho = self.youngs_modulus, self.poisson_ratio, self.density
        if not (math.isfinite(e) and e > 0.0):
            raise InvalidMaterialError(
                f"Material.youngs_modulus must be finite and > 0 [Pa], got {e!r}; "
                f"soft objects are around 1e4-1e7 Pa (the default is {YOUNGS_MODULUS:g})"
            )
        if not (math.isfinite(nu) and -1.0 < nu < 0.5):
            raise InvalidMaterialError(
                f"Material.poisson_ratio must lie in (-1, 0.5), got {nu!r}; "
                f"use e.g. 0.49 for nearly incompressible rubber (0.5 makes lambda infinite)"
            )
        if not (math.isfinite(rho) and rho > 0.0):
            raise InvalidMaterialError(
                f"Material.density must be finite and > 0 [kg/m^3], got {rho!r}; "
                f"water-like soft objects are about 1000"
            )

    @property
    def lame(self) -> tuple[float, float]:
        """Lame parameters (lambda, mu) of linear elasticity [Pa]."""
        e, nu = self.youngs_modulus, self.poisson_ratio
        mu = e / (2.0 * (1.0 + nu))
        lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        return lam, mu

    @property
    def bulk_modulus(self) -> float:
        """Bulk modulus K = lambda + 2/3 mu [Pa]."""
        lam, mu = self.lame
        return lam + 2.0 * mu / 3.0

    @property
    def stable_neohookean(self) -> tuple[float, float, float]:
        """Stable Neo-Hookean parameters (lambda' [Pa], mu' [Pa], alpha [-]).

        ``mu' = 4/3 mu``, ``lambda' = lambda + 5/6 mu`` and ``alpha = 1 + 3 mu' / (4 lambda')``:
        rest-stable, and the small-strain tangent equals linear elasticity with :attr:`lame`.
        ``lambda' > 0`` for every admissible Poisson ratio (it vanishes only at nu = -2.5).
        """
        lam, mu = self.lame
        mu_snh = 4.0 * mu / 3.0
        lam_snh = lam + 5.0 * mu / 6.0
        alpha = 1.0 + 0.75 * mu_snh / lam_snh
        return lam_snh, mu_snh, alpha
