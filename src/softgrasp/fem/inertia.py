"""Lumped masses, the implicit-Euler inertia term and body loads (gravity, frame acceleration).

Implicit (backward) Euler with time step h minimises, per step,

    E(x) = 1/(2 h^2) (x - x_hat)^T M (x - x_hat) + Psi(x) - f_body . x + contact terms,

with the lumped mass matrix M and the inertial prediction x_hat = x_prev + h v_prev. The body load
f_body = m_i (g - a) is a separate linear term (:func:`gravity_energy`, :func:`gravity_gradient`),
so the same code serves the quasi-static solver (no inertia, load only) and the dynamic one. If
you prefer to fold gravity into the prediction instead, :meth:`EnergyInertia.from_state` takes
``acceleration`` and adds h^2 (g - a) to x_hat; then do not add the body-load term as well (the
two differ only by a constant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from softgrasp.constants import GRAVITY_VECTOR
from softgrasp.errors import InvalidInputError
from softgrasp.geometry.mesh import TetMesh

__all__ = [
    "STANDARD_GRAVITY",
    "EnergyInertia",
    "body_acceleration",
    "gravity_energy",
    "gravity_gradient",
    "lumped_masses",
    "mass_matrix",
]

STANDARD_GRAVITY = GRAVITY_VECTOR
"""Gravitational acceleration in the world frame [m/s^2], z up, shape (3,), read-only: the
vector form of :data:`softgrasp.constants.GRAVITY` (9.81, the metrics' value; it was 9.80665)."""


def lumped_masses(mesh: TetMesh, density: float) -> NDArray[np.float64]:
    """Vertex masses [kg], shape (vertex_count,): a quarter of each adjacent tet's mass.

    Args:
        mesh: The rest mesh.
        density: Mass density [kg/m^3], > 0.

    Returns:
        Masses summing to ``density * mesh.volume``.
    """
    rho = float(density)
    if not (np.isfinite(rho) and rho > 0.0):
        raise InvalidInputError(f"density must be finite and > 0 [kg/m^3], got {density!r}")
    return rho * np.asarray(mesh.lumped_vertex_volumes, dtype=float)


def _vector3(values: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(values, dtype=float)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InvalidInputError(f"{name} must be a finite vector of shape (3,), got {a!r}")
    return a


def body_acceleration(
    gravity: ArrayLike = STANDARD_GRAVITY, frame_acceleration: ArrayLike = (0.0, 0.0, 0.0)
) -> NDArray[np.float64]:
    """Effective body acceleration g - a [m/s^2], shape (3,), in an accelerating frame.

    The quasi-static shake applies the load rho (g - a) in the gripper frame, where ``a`` is the
    gripper's acceleration.
    """
    return _vector3(gravity, "gravity") - _vector3(frame_acceleration, "frame_acceleration")


def _body_field(acceleration: ArrayLike, count: int) -> NDArray[np.float64]:
    """A uniform (3,) or per-vertex (count, 3) body acceleration, checked."""
    a = np.asarray(acceleration, dtype=float)
    if a.shape not in ((3,), (count, 3)) or not np.isfinite(a).all():
        raise InvalidInputError(
            f"acceleration must be a finite (3,) or ({count}, 3) array, got shape {a.shape}")
    return a


def gravity_energy(positions: ArrayLike, masses: ArrayLike, acceleration: ArrayLike) -> float:
    """Potential of the body load f_i = m_i * a_i [J]: -sum_i m_i a_i . x_i.

    Args:
        positions: Vertex positions [m], shape (n, 3).
        masses: Vertex masses [kg], shape (n,).
        acceleration: Body acceleration [m/s^2]: shape (3,) for a uniform load such as
            :func:`body_acceleration`, or (n, 3) per vertex (a lagged, per-step constant load
            such as the Euler force of a twist).
    """
    x = np.asarray(positions, dtype=float)
    m = np.asarray(masses, dtype=float)
    a = _body_field(acceleration, len(m))
    if a.ndim == 1:
        return -float(m @ (x @ a))
    return -float(np.einsum("i,ij,ij->", m, a, x))


def gravity_gradient(masses: ArrayLike, acceleration: ArrayLike) -> NDArray[np.float64]:
    """Gradient of :func:`gravity_energy` [N], shape (n, 3): -m_i * a_i (constant)."""
    m = np.asarray(masses, dtype=float)
    a = _body_field(acceleration, len(m))
    return -m[:, None] * (a[None, :] if a.ndim == 1 else a)


@dataclass(frozen=True, eq=False)
class EnergyInertia:
    """Implicit-Euler inertia term 1/(2 h^2) (x - x_hat)^T M (x - x_hat) [J].

    Build one per time step (e.g. with :meth:`from_state`); the Hessian M/h^2 is constant.

    Attributes:
        masses: Lumped vertex masses [kg], shape (n,).
        time_step: h [s], > 0.
        predicted_positions: x_hat [m], shape (n, 3).
    """

    masses: NDArray[np.float64]
    time_step: float
    predicted_positions: NDArray[np.float64]

    def __post_init__(self) -> None:
        m = np.array(self.masses, dtype=float)
        x_hat = np.array(self.predicted_positions, dtype=float)
        h = float(self.time_step)
        if m.ndim != 1 or not (np.isfinite(m).all() and (m > 0).all()):
            raise InvalidInputError("masses must be a 1-D array of finite positive values [kg]")
        if x_hat.shape != (len(m), 3) or not np.isfinite(x_hat).all():
            raise InvalidInputError(
                f"predicted_positions must be finite with shape ({len(m)}, 3), got {x_hat.shape}"
            )
        if not (np.isfinite(h) and h > 0.0):
            raise InvalidInputError(f"time_step must be finite and > 0 [s], got {self.time_step!r}")
        m.flags.writeable = False
        x_hat.flags.writeable = False
        object.__setattr__(self, "masses", m)
        object.__setattr__(self, "predicted_positions", x_hat)
        object.__setattr__(self, "time_step", h)

    @classmethod
    def from_state(
        cls,
        masses: ArrayLike,
        time_step: float,
        positions: ArrayLike,
        velocities: ArrayLike,
        *,
        acceleration: ArrayLike | None = None,
    ) -> EnergyInertia:
        """Inertia term for the step that starts at (positions [m], velocities [m/s]), (n, 3).

        x_hat = x + h v, plus h^2 * acceleration when ``acceleration`` [m/s^2] (3,) is given
        (gravity folded into the prediction; then add no separate body-load term).
        """
        h = float(time_step)
        x_hat = np.asarray(positions, dtype=float) + h * np.asarray(velocities, dtype=float)
        if acceleration is not None:
            x_hat = x_hat + h * h * _vector3(acceleration, "acceleration")
        return cls(np.asarray(masses, dtype=float), h, x_hat)

    def value(self, positions: ArrayLike) -> float:
        """Inertia energy [J] at positions [m], shape (n, 3)."""
        d = np.asarray(positions, dtype=float) - self.predicted_positions
        return 0.5 / self.time_step**2 * float(self.masses @ np.einsum("ij,ij->i", d, d))

    def gradient(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Gradient [N], shape (n, 3): M (x - x_hat) / h^2."""
        d = np.asarray(positions, dtype=float) - self.predicted_positions
        return self.masses[:, None] * d / self.time_step**2

    def hessian(self, positions: ArrayLike | None = None) -> sp.csr_matrix:
        """Hessian [N/m], (3n, 3n) diagonal CSR: M / h^2 (independent of positions)."""
        return sp.diags(np.repeat(self.masses, 3) / self.time_step**2, format="csr")

    def velocities(self, positions: ArrayLike, previous_positions: ArrayLike) -> NDArray:
        """Backward-Euler velocity update (x_new - x_prev) / h [m/s], shape (n, 3)."""
        x = np.asarray(positions, dtype=float)
        return (x - np.asarray(previous_positions, dtype=float)) / self.time_step


def mass_matrix(masses: ArrayLike) -> sp.csr_matrix:
    """Lumped mass matrix [kg], (3n, 3n) diagonal CSR, row-major DOFs (for the 1e-6 M shift)."""
    return sp.diags(np.repeat(np.asarray(masses, dtype=float), 3), format="csr")
