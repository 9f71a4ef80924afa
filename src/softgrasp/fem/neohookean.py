"""Stable Neo-Hookean elasticity on linear tets: energy, gradient, PSD-projected Hessian, stresses.

:class:`ElasticModel` precomputes everything that depends only on the rest mesh (inverse rest edge
matrices, rest volumes, the CSR pattern of the global Hessian and where each element block's
entries sit in it), so a Newton iteration costs one numba pass over the tets. DOFs are row-major:
vertex i's x, y, z are entries 3i, 3i+1, 3i+2 (as in ipctk); ``gradient.reshape(-1)`` gives the
flat vector.

The energy is defined (and finite) for inverted tets (J <= 0); the solver should still detect
inversion with :meth:`ElasticModel.min_jacobian`.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidInputError
from softgrasp.fem import _snh_kernels as _k
from softgrasp.fem.material import Material
from softgrasp.geometry.mesh import TetMesh

__all__ = ["ElasticModel", "von_mises_stress"]


def _readonly(values: NDArray) -> NDArray:
    values.flags.writeable = False
    return values


def von_mises_stress(stress: ArrayLike) -> NDArray[np.float64]:
    """Von Mises equivalent stress [Pa] of (symmetric) stress tensors.

    sqrt(((s11 - s22)^2 + (s22 - s33)^2 + (s33 - s11)^2) / 2 + 3 (s12^2 + s23^2 + s31^2)),
    from the symmetric part of each tensor.

    Args:
        stress: Stress tensors [Pa], shape (..., 3, 3).

    Returns:
        Von Mises stress [Pa], shape (...).
    """
    s = np.asarray(stress, dtype=float)
    s = 0.5 * (s + np.swapaxes(s, -1, -2))
    d = s[..., 0, 0], s[..., 1, 1], s[..., 2, 2]
    normal = ((d[0] - d[1]) ** 2 + (d[1] - d[2]) ** 2 + (d[2] - d[0]) ** 2) / 2.0
    shear = 3.0 * (s[..., 0, 1] ** 2 + s[..., 1, 2] ** 2 + s[..., 2, 0] ** 2)
    return np.sqrt(normal + shear)


class ElasticModel:
    """Stable Neo-Hookean elastic energy of a tet mesh (Smith et al. 2018).

    Args:
        mesh: The rest mesh.
        material: Elastic parameters; only ``youngs_modulus`` and ``poisson_ratio`` are used.

    Attributes:
        mesh: The rest mesh.
        material: The material.
        dm_inv: Inverse rest edge matrices Dm^-1 [1/m], shape (tet_count, 3, 3), read-only.
        rest_volumes: Rest tet volumes [m^3], shape (tet_count,), read-only.

    All methods take ``positions``: deformed vertex positions [m], shape (vertex_count, 3).
    """

    def __init__(self, mesh: TetMesh, material: Material | None = None):
        self.mesh = mesh
        self.material = Material() if material is None else material
        self._tets = np.ascontiguousarray(mesh.tets, dtype=np.int64)
        corners = mesh.rest_positions[self._tets]  # (m, 4, 3)
        dm = np.swapaxes(corners[:, 1:] - corners[:, :1], 1, 2)  # edge vectors as columns
        self.dm_inv = _readonly(np.ascontiguousarray(np.linalg.inv(dm)))
        self.rest_volumes = _readonly(np.ascontiguousarray(mesh.rest_volumes, dtype=float))
        lam, mu, alpha = self.material.stable_neohookean
        self._params = (float(lam), float(mu), float(alpha))
        # Constant that makes the rest energy exactly zero (the log term is 0 at I_C = 3).
        self._psi0 = 0.5 * lam * (1.0 - alpha) ** 2

    # -- sparsity pattern --------------------------------------------------------------------

    @cached_property
    def _pattern(self) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.int32]]:
        """CSR (indptr, indices) of the 3n x 3n Hessian and the (m, 16) vertex-pair ranks.

        The sorted row-major CSR of all DOF pairs that share a tet, built from the vertex
        adjacency (16 vertex pairs per tet instead of 144 DOF pairs, no global sort) by
        :func:`~softgrasp.fem._snh_kernels.hessian_pattern`. Entry (3 a_l + r, 3 b_l + c) of
        tet e's block sits at ``indptr[3 a + r] + 3 rank[e, 4 a_l + b_l] + c``: 16 small
        integers per tet locate its 144 entries.
        """
        indptr, indices, rank = _k.hessian_pattern(self._tets, self.mesh.vertex_count)
        return _readonly(indptr), _readonly(indices), _readonly(rank)

    @property
    def hessian_pattern(self) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        """CSR (indptr, indices) of the Hessian, the same (read-only) arrays on every call."""
        indptr, indices, _ = self._pattern
        return indptr, indices

    @cached_property
    def diagonal_positions(self) -> NDArray[np.int64]:
        """Where the diagonal entries sit in the Hessian's CSR ``data`` (the pattern is fixed),
        shape (3 vertex_count,): callers add a diagonal shift in place through them. Every DOF
        has one, since TetMesh refuses vertices that belong to no tet."""
        indptr, indices, _ = self._pattern
        rows = np.repeat(np.arange(self.dof_count), np.diff(indptr))
        return _readonly(np.flatnonzero(indices == rows))

    @property
    def dof_count(self) -> int:
        """Number of DOFs, 3 * vertex_count."""
        return 3 * self.mesh.vertex_count

    @property
    def hessian_nnz(self) -> int:
        """Stored entries of the global Hessian (both triangles)."""
        return len(self._pattern[1])

    def _x(self, positions: ArrayLike) -> NDArray[np.float64]:
        x = np.ascontiguousarray(positions, dtype=np.float64)
        if x.shape != (self.mesh.vertex_count, 3):
            raise InvalidInputError(
                f"positions must have shape ({self.mesh.vertex_count}, 3), got {x.shape}"
            )
        return x

    # -- energy and derivatives ----------------------------------------------------------------

    def energy(self, positions: ArrayLike) -> float:
        """Total elastic energy [J]."""
        return float(
            _k.energy(self._x(positions), self._tets, self.dm_inv, self.rest_volumes,
                      *self._params, self._psi0)
        )

    def tet_energies(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Elastic energy of each tet [J], shape (tet_count,)."""
        return _k.tet_energies(self._x(positions), self._tets, self.dm_inv, self.rest_volumes,
                               *self._params, self._psi0)

    def energy_gradient(self, positions: ArrayLike) -> tuple[float, NDArray[np.float64]]:
        """Energy [J] and its gradient [N], shape (vertex_count, 3) (minus the elastic forces)."""
        value, grad = _k.energy_gradient(self._x(positions), self._tets, self.dm_inv,
                                         self.rest_volumes, *self._params, self._psi0)
        return float(value), grad

    def energy_gradient_hessian(
        self, positions: ArrayLike, *, project: bool = True
    ) -> tuple[float, NDArray[np.float64], sp.csr_matrix]:
        """Energy [J], gradient [N] (vertex_count, 3) and Hessian [N/m] (3n, 3n) CSR.

        Args:
            positions: Deformed positions [m], shape (vertex_count, 3).
            project: Clamp each element Hessian's negative eigenvalues to zero with the analytic
                Stable Neo-Hookean eigen-system, so the result is symmetric positive
                semi-definite. With ``False`` the exact Hessian is returned.

        Returns:
            ``(energy, gradient, hessian)``; the Hessian has canonical CSR format (sorted
            indices, no duplicates) and the same pattern on every call.
        """
        indptr, indices, _ = self._pattern
        value, grad, data = self.energy_gradient_hessian_data(positions, project=project)
        n = self.dof_count
        # Copies of the pattern so callers may modify the matrix in place.
        hessian = sp.csr_matrix((data, indices.copy(), indptr.copy()), shape=(n, n))
        hessian.has_sorted_indices = True
        hessian.has_canonical_format = True
        return float(value), grad, hessian

    def energy_gradient_hessian_data(
        self, positions: ArrayLike, *, project: bool = True
    ) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`energy_gradient_hessian` without the matrix object: energy [J], gradient [N]
        (vertex_count, 3) and the Hessian's CSR data [N/m], shape (:attr:`hessian_nnz`,), in
        the fixed :attr:`hessian_pattern` (a new array the caller may modify)."""
        indptr, indices, rank = self._pattern
        value, grad, data = _k.energy_gradient_hessian(
            self._x(positions), self._tets, self.dm_inv, self.rest_volumes, *self._params,
            self._psi0, bool(project), indptr, rank, len(indices),
        )
        return float(value), grad, data

    def element_hessians(self, positions: ArrayLike, *, project: bool = True) -> NDArray:
        """Per-tet Hessians [N/m], shape (tet_count, 12, 12), DOFs (local node, coordinate)."""
        return _k.element_hessians(self._x(positions), self._tets, self.dm_inv,
                                   self.rest_volumes, *self._params, bool(project))

    # -- kinematics and stress -----------------------------------------------------------------

    def deformation_gradients(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Deformation gradient F of each tet [-], shape (tet_count, 3, 3)."""
        return _k.deformation_gradients(self._x(positions), self._tets, self.dm_inv)

    def jacobians(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Volume ratio J = det F of each tet [-], shape (tet_count,); J <= 0 means inverted."""
        return _k.jacobians(self._x(positions), self._tets, self.dm_inv)

    def min_jacobian(self, positions: ArrayLike) -> float:
        """Smallest J = det F over the tets [-]; <= 0 means at least one tet is inverted."""
        return float(self.jacobians(positions).min())

    def first_piola(self, positions: ArrayLike) -> NDArray[np.float64]:
        """First Piola-Kirchhoff stress P = dPsi/dF of each tet [Pa], shape (tet_count, 3, 3)."""
        lam, mu, alpha = self._params
        return _k.first_piola(self._x(positions), self._tets, self.dm_inv, lam, mu, alpha)

    def cauchy_stress(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Cauchy (true) stress sigma = P F^T / J of each tet [Pa], shape (tet_count, 3, 3).

        Inverted or collapsed tets (J <= 0) have no physical Cauchy stress: their entries are NaN,
        so a maximum over the object should use ``np.nanmax`` (or check :meth:`min_jacobian`).
        """
        f = self.deformation_gradients(positions)
        p = self.first_piola(positions)
        j = np.linalg.det(f)
        sigma = p @ np.swapaxes(f, 1, 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            sigma = sigma / j[:, None, None]
        sigma[j <= 0.0] = np.nan
        return sigma

    def von_mises(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Von Mises stress of each tet's Cauchy stress [Pa], shape (tet_count,); NaN if J <= 0."""
        return von_mises_stress(self.cauchy_stress(positions))
