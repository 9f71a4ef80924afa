"""Numba kernels for the Stable Neo-Hookean elastic energy on linear tets (private).

Every kernel loops over tets serially (no ``prange``: deterministic sums, and the simulator may
run grasps in parallel processes). ``fastmath`` is off so the kernels agree with the NumPy
reference to rounding. Conventions: ``positions`` (n, 3), ``tets`` (m, 4), ``dm_inv`` (m, 3, 3)
the inverse rest edge matrices, ``volumes`` (m,) the rest volumes; F = Ds Dm^-1 with
Ds = [x1 - x0, x2 - x0, x3 - x0] (edge vectors as columns).

The energy density (see :mod:`softgrasp.fem.material`) is

    Psi = mu/2 (I_C - 3) + lam/2 (J - alpha)^2 - mu/2 log((I_C + 1) / 4) - lam/2 (1 - alpha)^2

with the re-parameterised (lam, mu, alpha). Its Hessian with respect to F has the analytic
eigen-system of Smith et al. 2018 (section 4) in the rotation-variant SVD F = U diag(s) V^T:
three twist modes (eigenvalue a + b s_k), three flip modes (a - b s_k), with a = mu (1 - 1/(I_C+1))
and b = lam (J - alpha), and three scaling modes from the 3x3 Hessian in s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_INV_SQRT2 = 1.0 / math.sqrt(2.0)


@njit(cache=True)
def _deformation_gradient(positions, tets, dm_inv, e, f):
    """Write F of tet ``e`` into ``f`` (3, 3)."""
    i0, i1, i2, i3 = tets[e, 0], tets[e, 1], tets[e, 2], tets[e, 3]
    for r in range(3):
        x0 = positions[i0, r]
        d0 = positions[i1, r] - x0
        d1 = positions[i2, r] - x0
        d2 = positions[i3, r] - x0
        for c in range(3):
            f[r, c] = d0 * dm_inv[e, 0, c] + d1 * dm_inv[e, 1, c] + d2 * dm_inv[e, 2, c]


@njit(cache=True)
def _det3(f):
    return (
        f[0, 0] * (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1])
        - f[0, 1] * (f[1, 0] * f[2, 2] - f[1, 2] * f[2, 0])
        + f[0, 2] * (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0])
    )


@njit(cache=True)
def _cofactor(f, out):
    """out = dJ/dF = det(F) F^-T (defined for singular F too)."""
    out[0, 0] = f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1]
    out[0, 1] = f[1, 2] * f[2, 0] - f[1, 0] * f[2, 2]
    out[0, 2] = f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]
    out[1, 0] = f[0, 2] * f[2, 1] - f[0, 1] * f[2, 2]
    out[1, 1] = f[0, 0] * f[2, 2] - f[0, 2] * f[2, 0]
    out[1, 2] = f[0, 1] * f[2, 0] - f[0, 0] * f[2, 1]
    out[2, 0] = f[0, 1] * f[1, 2] - f[0, 2] * f[1, 1]
    out[2, 1] = f[0, 2] * f[1, 0] - f[0, 0] * f[1, 2]
    out[2, 2] = f[0, 0] * f[1, 1] - f[0, 1] * f[1, 0]


@njit(cache=True)
def _energy_density(f, lam, mu, alpha, psi0):
    ic = 0.0
    for r in range(3):
        for c in range(3):
            ic += f[r, c] * f[r, c]
    j = _det3(f)
    return (
        0.5 * mu * (ic - 3.0)
        + 0.5 * lam * (j - alpha) ** 2
        - 0.5 * mu * math.log((ic + 1.0) / 4.0)
        - psi0
    )


@njit(cache=True)
def _first_piola(f, lam, mu, alpha, cof, out):
    """out = dPsi/dF; ``cof`` is scratch (3, 3)."""
    ic = 0.0
    for r in range(3):
        for c in range(3):
            ic += f[r, c] * f[r, c]
    j = _det3(f)
    _cofactor(f, cof)
    a = mu * (1.0 - 1.0 / (ic + 1.0))
    b = lam * (j - alpha)
    for r in range(3):
        for c in range(3):
            out[r, c] = a * f[r, c] + b * cof[r, c]


@njit(cache=True)
def _jacobi_eigh3(a, w, v):
    """Eigen-decompose the symmetric 3x3 ``a`` in place by cyclic Jacobi.

    On return ``w`` holds the eigenvalues and the columns of ``v`` the orthonormal eigenvectors
    (``a`` is destroyed). A rotation is skipped when |a_pq| is negligible relative to
    sqrt(|a_pp a_qq|), which keeps small eigenvalues relatively accurate.
    """
    for r in range(3):
        for c in range(3):
            v[r, c] = 1.0 if r == c else 0.0
    for _sweep in range(32):
        rotated = False
        for pair in range(3):
            if pair == 0:
                p, q = 0, 1
            elif pair == 1:
                p, q = 0, 2
            else:
                p, q = 1, 2
            apq = a[p, q]
            if apq == 0.0:
                continue
            scale = math.sqrt(abs(a[p, p] * a[q, q]))
            if abs(apq) <= 1e-18 * scale:
                a[p, q] = 0.0
                a[q, p] = 0.0
                continue
            rotated = True
            tau = (a[q, q] - a[p, p]) / (2.0 * apq)
            if tau >= 0.0:
                t = 1.0 / (tau + math.sqrt(1.0 + tau * tau))
            else:
                t = -1.0 / (-tau + math.sqrt(1.0 + tau * tau))
            c = 1.0 / math.sqrt(1.0 + t * t)
            s = t * c
            for k in range(3):  # a <- a J
                akp = a[k, p]
                akq = a[k, q]
                a[k, p] = c * akp - s * akq
                a[k, q] = s * akp + c * akq
            for k in range(3):  # a <- J^T a
                apk = a[p, k]
                aqk = a[q, k]
                a[p, k] = c * apk - s * aqk
                a[q, k] = s * apk + c * aqk
            a[p, q] = 0.0
            a[q, p] = 0.0
            for k in range(3):  # v <- v J
                vkp = v[k, p]
                vkq = v[k, q]
                v[k, p] = c * vkp - s * vkq
                v[k, q] = s * vkp + c * vkq
        if not rotated:
            break
    for k in range(3):
        w[k] = a[k, k]


@njit(cache=True)
def _svd3_rotation_variant(f, u, s, v, scratch, w, vv):
    """F = U diag(s) V^T with det U = det V = +1, s[0] >= s[1] >= |s[2]|; s[2] < 0 iff J < 0.

    V from Jacobi on F^T F, U by Gram-Schmidt on the columns of F V (which are orthogonal), so a
    rank-deficient F still yields orthonormal U. ``scratch``, ``vv`` (3, 3) and ``w`` (3,) are
    workspace.
    """
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(3):
                acc += f[k, r] * f[k, c]
            scratch[r, c] = acc
    _jacobi_eigh3(scratch, w, vv)
    # Sort eigenvalues of F^T F descending (3 elements: explicit order).
    o0, o1, o2 = 0, 1, 2
    if w[o0] < w[o1]:
        o0, o1 = o1, o0
    if w[o1] < w[o2]:
        o1, o2 = o2, o1
    if w[o0] < w[o1]:
        o0, o1 = o1, o0
    for r in range(3):
        v[r, 0] = vv[r, o0]
        v[r, 1] = vv[r, o1]
        v[r, 2] = vv[r, o2]
    det_v = _det3(v)
    if det_v < 0.0:
        for r in range(3):
            v[r, 2] = -v[r, 2]
    # B = F V; its columns are U's columns scaled by the singular values.
    for r in range(3):
        for c in range(3):
            scratch[r, c] = f[r, 0] * v[0, c] + f[r, 1] * v[1, c] + f[r, 2] * v[2, c]
    n0 = math.sqrt(scratch[0, 0] ** 2 + scratch[1, 0] ** 2 + scratch[2, 0] ** 2)
    if n0 <= 1e-300:
        for r in range(3):
            for c in range(3):
                u[r, c] = 1.0 if r == c else 0.0
    else:
        for r in range(3):
            u[r, 0] = scratch[r, 0] / n0
        proj = u[0, 0] * scratch[0, 1] + u[1, 0] * scratch[1, 1] + u[2, 0] * scratch[2, 1]
        b0 = scratch[0, 1] - proj * u[0, 0]
        b1 = scratch[1, 1] - proj * u[1, 0]
        b2 = scratch[2, 1] - proj * u[2, 0]
        n1 = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        if n1 <= 1e-30 * n0:
            # F has rank <= 1: any unit vector orthogonal to u0 is a valid second column.
            a0, a1, a2 = abs(u[0, 0]), abs(u[1, 0]), abs(u[2, 0])
            if a0 <= a1 and a0 <= a2:
                e0, e1, e2 = 1.0, 0.0, 0.0
            elif a1 <= a2:
                e0, e1, e2 = 0.0, 1.0, 0.0
            else:
                e0, e1, e2 = 0.0, 0.0, 1.0
            b0 = u[1, 0] * e2 - u[2, 0] * e1
            b1 = u[2, 0] * e0 - u[0, 0] * e2
            b2 = u[0, 0] * e1 - u[1, 0] * e0
            n1 = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        u[0, 1] = b0 / n1
        u[1, 1] = b1 / n1
        u[2, 1] = b2 / n1
        u[0, 2] = u[1, 0] * u[2, 1] - u[2, 0] * u[1, 1]
        u[1, 2] = u[2, 0] * u[0, 1] - u[0, 0] * u[2, 1]
        u[2, 2] = u[0, 0] * u[1, 1] - u[1, 0] * u[0, 1]
    for c in range(3):
        s[c] = u[0, c] * scratch[0, c] + u[1, c] * scratch[1, c] + u[2, c] * scratch[2, c]


@njit(cache=True)
def _add_mode(q, dmi, weight, h12, wv):
    """h12 += weight * w w^T with w = G^T vec(q): the 12-vector of the F-direction ``q``.

    ``dmi`` is the tet's Dm^-1 (3, 3), ``wv`` scratch (12,).
    """
    for r in range(3):
        s0 = 0.0
        for a in range(3):
            # (q Dm^-T)[r, a] = sum_c q[r, c] dmi[a, c]: node a + 1, coordinate r.
            val = q[r, 0] * dmi[a, 0] + q[r, 1] * dmi[a, 1] + q[r, 2] * dmi[a, 2]
            wv[3 * (a + 1) + r] = val
            s0 += val
        wv[r] = -s0
    for i in range(12):
        wi = weight * wv[i]
        for k in range(i, 12):
            h12[i, k] += wi * wv[k]


@njit(cache=True)
def _hessian_workspace():
    """Scratch for :func:`_tet_hessian`: (mats (8, 3, 3), vecs (4, 3), wv (12,)), allocated once."""
    return np.empty((8, 3, 3)), np.empty((4, 3)), np.empty(12)


@njit(cache=True)
def _tet_hessian(f, dmi, volume, lam, mu, alpha, project, h12, mats, vecs, wv):
    """Element Hessian (12, 12) [N/m] of tet energy, PSD-projected if ``project``.

    Built as sum_k volume * max(lambda_k, 0) (G^T q_k)(G^T q_k)^T over the nine analytic
    eigenpairs (lambda_k, q_k) of d2Psi/dF2. Fills ``h12`` completely (both triangles).
    ``mats``, ``vecs``, ``wv`` come from :func:`_hessian_workspace` (no allocation per tet).
    """
    u, v, q, k3, ev, scratch, vv = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5], mats[6]
    s, ew, w3 = vecs[0], vecs[1], vecs[2]
    _svd3_rotation_variant(f, u, s, v, scratch, w3, vv)
    ic = s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
    j = s[0] * s[1] * s[2]
    a = mu * (1.0 - 1.0 / (ic + 1.0))
    b = lam * (j - alpha)
    c2 = 2.0 * mu / ((ic + 1.0) * (ic + 1.0))
    for i in range(12):
        for k in range(12):
            h12[i, k] = 0.0
    # Twist (a + b s_k) and flip (a - b s_k) modes in the plane (i, jj) of U and V columns.
    for k in range(3):
        if k == 0:
            i, jj = 1, 2
        elif k == 1:
            i, jj = 0, 2
        else:
            i, jj = 0, 1
        for sign in (1.0, -1.0):
            lam_k = a + sign * b * s[k]
            if project and lam_k <= 0.0:
                continue
            for r in range(3):
                for c in range(3):
                    q[r, c] = _INV_SQRT2 * (u[r, i] * v[c, jj] - sign * u[r, jj] * v[c, i])
            _add_mode(q, dmi, volume * lam_k, h12, wv)
    # Scaling modes: the 3x3 Hessian of Psi(s0, s1, s2).
    g0, g1, g2 = s[1] * s[2], s[0] * s[2], s[0] * s[1]
    k3[0, 0] = a + c2 * s[0] * s[0] + lam * g0 * g0
    k3[1, 1] = a + c2 * s[1] * s[1] + lam * g1 * g1
    k3[2, 2] = a + c2 * s[2] * s[2] + lam * g2 * g2
    k3[0, 1] = c2 * s[0] * s[1] + lam * g0 * g1 + b * s[2]
    k3[0, 2] = c2 * s[0] * s[2] + lam * g0 * g2 + b * s[1]
    k3[1, 2] = c2 * s[1] * s[2] + lam * g1 * g2 + b * s[0]
    k3[1, 0] = k3[0, 1]
    k3[2, 0] = k3[0, 2]
    k3[2, 1] = k3[1, 2]
    _jacobi_eigh3(k3, ew, ev)
    for m in range(3):
        lam_k = ew[m]
        if project and lam_k <= 0.0:
            continue
        for r in range(3):
            for c in range(3):
                q[r, c] = (
                    u[r, 0] * ev[0, m] * v[c, 0]
                    + u[r, 1] * ev[1, m] * v[c, 1]
                    + u[r, 2] * ev[2, m] * v[c, 2]
                )
        _add_mode(q, dmi, volume * lam_k, h12, wv)
    for i in range(12):
        for k in range(i):
            h12[i, k] = h12[k, i]


@njit(cache=True)
def _add_gradient(tets, e, p, dmi, volume, grad):
    """grad[tet nodes] += volume * P Dm^-T (node 0 gets minus the sum)."""
    for r in range(3):
        s0 = 0.0
        for a in range(3):
            val = volume * (p[r, 0] * dmi[a, 0] + p[r, 1] * dmi[a, 1] + p[r, 2] * dmi[a, 2])
            grad[tets[e, a + 1], r] += val
            s0 += val
        grad[tets[e, 0], r] -= s0


@njit(cache=True)
def tet_energies(positions, tets, dm_inv, volumes, lam, mu, alpha, psi0):
    """Energy of each tet [J], shape (m,)."""
    m = tets.shape[0]
    out = np.empty(m)
    f = np.empty((3, 3))
    for e in range(m):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        out[e] = volumes[e] * _energy_density(f, lam, mu, alpha, psi0)
    return out


@njit(cache=True)
def energy(positions, tets, dm_inv, volumes, lam, mu, alpha, psi0):
    """Total elastic energy [J]."""
    total = 0.0
    f = np.empty((3, 3))
    for e in range(tets.shape[0]):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        total += volumes[e] * _energy_density(f, lam, mu, alpha, psi0)
    return total


@njit(cache=True)
def energy_gradient(positions, tets, dm_inv, volumes, lam, mu, alpha, psi0):
    """Total energy [J] and gradient [N], shape (n, 3)."""
    grad = np.zeros(positions.shape)
    total = 0.0
    f = np.empty((3, 3))
    p = np.empty((3, 3))
    cof = np.empty((3, 3))
    for e in range(tets.shape[0]):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        total += volumes[e] * _energy_density(f, lam, mu, alpha, psi0)
        _first_piola(f, lam, mu, alpha, cof, p)
        _add_gradient(tets, e, p, dm_inv[e], volumes[e], grad)
    return total, grad


@njit(cache=True)
def energy_gradient_hessian(
    positions, tets, dm_inv, volumes, lam, mu, alpha, psi0, project, indptr, rank, nnz
):
    """Energy [J], gradient [N] (n, 3) and the CSR data (nnz,) of the global Hessian [N/m].

    Entry (3 a_l + r, 3 b_l + c) of tet e's 12x12 block goes to CSR slot
    ``indptr[3 a + r] + 3 rank[e, 4 a_l + b_l] + c`` (a, b the tet's vertices a_l, b_l; see
    :func:`hessian_pattern`), added in element order, then row-major within the block.
    """
    grad = np.zeros(positions.shape)
    data = np.zeros(nnz)
    total = 0.0
    f = np.empty((3, 3))
    p = np.empty((3, 3))
    cof = np.empty((3, 3))
    h12 = np.empty((12, 12))
    mats, vecs, wv = _hessian_workspace()
    for e in range(tets.shape[0]):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        total += volumes[e] * _energy_density(f, lam, mu, alpha, psi0)
        _first_piola(f, lam, mu, alpha, cof, p)
        _add_gradient(tets, e, p, dm_inv[e], volumes[e], grad)
        _tet_hessian(f, dm_inv[e], volumes[e], lam, mu, alpha, project, h12, mats, vecs, wv)
        for al in range(4):
            a = tets[e, al]
            for r in range(3):
                row = indptr[3 * a + r]
                i = 3 * al + r
                for bl in range(4):
                    slot = row + 3 * rank[e, 4 * al + bl]
                    for c in range(3):
                        data[slot + c] += h12[i, 3 * bl + c]
    return total, grad, data


@njit(cache=True)
def element_hessians(positions, tets, dm_inv, volumes, lam, mu, alpha, project):
    """Per-tet Hessians [N/m], shape (m, 12, 12), DOF order (node, coordinate)."""
    m = tets.shape[0]
    out = np.empty((m, 12, 12))
    f = np.empty((3, 3))
    h12 = np.empty((12, 12))
    mats, vecs, wv = _hessian_workspace()
    for e in range(m):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        _tet_hessian(f, dm_inv[e], volumes[e], lam, mu, alpha, project, h12, mats, vecs, wv)
        out[e] = h12
    return out


@njit(cache=True)
def deformation_gradients(positions, tets, dm_inv):
    """F of each tet, shape (m, 3, 3)."""
    m = tets.shape[0]
    out = np.empty((m, 3, 3))
    f = np.empty((3, 3))
    for e in range(m):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        out[e] = f
    return out


@njit(cache=True)
def first_piola(positions, tets, dm_inv, lam, mu, alpha):
    """First Piola-Kirchhoff stress of each tet [Pa], shape (m, 3, 3)."""
    m = tets.shape[0]
    out = np.empty((m, 3, 3))
    f = np.empty((3, 3))
    p = np.empty((3, 3))
    cof = np.empty((3, 3))
    for e in range(m):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        _first_piola(f, lam, mu, alpha, cof, p)
        out[e] = p
    return out


@njit(cache=True)
def jacobians(positions, tets, dm_inv):
    """J = det F of each tet, shape (m,)."""
    m = tets.shape[0]
    out = np.empty(m)
    f = np.empty((3, 3))
    for e in range(m):
        _deformation_gradient(positions, tets, dm_inv, e, f)
        out[e] = _det3(f)
    return out


@njit(cache=True)
def hessian_pattern(tets, vertex_count):
    """CSR (indptr, indices) of the 3n x 3n Hessian of a tet mesh and the (m, 16) ranks.

    The vertex adjacency (vertices sharing a tet, each row sorted) expanded to 3x3 blocks:
    row 3a + r holds columns 3b + c for every neighbour b of a and c = 0, 1, 2. Entry
    (i, k) = (3 a_l + r, 3 b_l + c) of tet e (local nodes a_l, b_l) sits in row 3a + r at
    3 rank(b in a's neighbours) + c; ``rank[e, 4 a_l + b_l]`` holds that rank.
    """
    n = vertex_count
    m = tets.shape[0]
    # Tets of each vertex (CSR by counting).
    count = np.zeros(n + 1, dtype=np.int64)
    for e in range(m):
        for a in range(4):
            count[tets[e, a] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    incident = np.empty(4 * m, dtype=np.int64)
    fill = count[:-1].copy()
    for e in range(m):
        for a in range(4):
            v = tets[e, a]
            incident[fill[v]] = e
            fill[v] += 1
    # Sorted neighbours of each vertex (itself included).
    mark = np.full(n, -1, dtype=np.int64)
    degree = np.zeros(n, dtype=np.int64)
    neighbours = np.empty(16 * m, dtype=np.int64)  # at most 4 per incidence
    vptr = np.zeros(n + 1, dtype=np.int64)
    for v in range(n):
        start = vptr[v]
        size = 0
        for t in range(count[v], count[v + 1]):
            e = incident[t]
            for b in range(4):
                w = tets[e, b]
                if mark[w] != v:
                    mark[w] = v
                    # insertion into the sorted run neighbours[start:start + size]
                    j = start + size
                    while j > start and neighbours[j - 1] > w:
                        neighbours[j] = neighbours[j - 1]
                        j -= 1
                    neighbours[j] = w
                    size += 1
        degree[v] = size
        vptr[v + 1] = start + size
    pairs = vptr[n]
    indptr = np.empty(3 * n + 1, dtype=np.int32)
    for v in range(n):
        for r in range(3):
            indptr[3 * v + r] = 9 * vptr[v] + 3 * r * degree[v]
    indptr[3 * n] = 9 * pairs
    indices = np.empty(9 * pairs, dtype=np.int32)
    for v in range(n):
        for r in range(3):
            row = indptr[3 * v + r]
            for p in range(degree[v]):
                for c in range(3):
                    indices[row + 3 * p + c] = 3 * neighbours[vptr[v] + p] + c
    rank = np.empty((m, 16), dtype=np.int32)
    for e in range(m):
        for al in range(4):
            a = tets[e, al]
            for bl in range(4):
                b = tets[e, bl]
                lo = vptr[a]
                hi = vptr[a + 1]
                while lo < hi:  # rank of b among a's sorted neighbours
                    mid = (lo + hi) // 2
                    if neighbours[mid] < b:
                        lo = mid + 1
                    else:
                        hi = mid
                rank[e, 4 * al + bl] = lo - vptr[a]
    return indptr, indices, rank
