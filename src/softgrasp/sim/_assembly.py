"""The Newton matrix of a step in a fixed sparsity pattern (``docs/engine.md#newton-cost``).

Over q = [u, s] the matrix is

    A = [[K, c], [c^T, d]] = E + shift + J^T H J,

E the projected elastic Hessian (the fixed pattern of :class:`~softgrasp.fem.neohookean.
ElasticModel`), H the contact Hessians over the collision vertices and J the constant kinematic
map (``docs/engine.md#dofs``): a selection for the object's surface DOFs and, for every finger
DOF l, the column of s with weight w_l = +/- a component of the closing axis. J^T H J is
therefore a scatter, not a sparse triple product:

- K[a, b] = E[a, b] + H[k_a, k_b] for object DOFs a, b (k_a the collision DOF of a). A contact
  block couples the vertices of one surface primitive, which share a tet, so K keeps E's pattern
  (object self-contact between distant vertices is the exception; :meth:`NewtonAssembly.assemble`
  then says so and the caller takes the general path);
- c[b] = sum_l w_l H[l, k_b] and d = shift_s + sum_l' (sum_l w_l H[l, l']) w_l' over finger DOFs.

The kernels add in exactly the order the sparse product ``(J^T @ H) @ J`` that they replace adds
(SciPy's SMMP: the first product accumulates row s over l ascending, the second reads that row
in reverse order of first appearance), and the contact Hessians are summed in the order of the
potentials with entries that sum to zero dropped, so the matrix, and every number downstream,
is the same to the last bit as the general path's (``tests/sim/test_assembly.py``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from numpy.typing import NDArray

from softgrasp.fem.linear_solver import BorderedMatrix
from softgrasp.fem.neohookean import ElasticModel

__all__ = ["NewtonAssembly"]


@njit(cache=True)
def _scatter_hessian(indptr, indices, data, object_dof, k_indptr, k_indices, k_contact,
                     finger_rows, finger_cols, finger_values, count):
    """Add one contact Hessian (CSC over collision DOFs) into the object block and collect its
    finger rows.

    Entries between two object DOFs are added to ``k_contact`` (aligned with the block's CSR
    data); entries in a finger row are appended to the ``finger_*`` buffers from ``count`` on
    (column by column, so each row's entries come in ascending column order). Entries in an
    object row and a finger column are the border's transpose, which the solver never reads.

    Returns:
        The new count, or -1 if an object-object entry lies outside the block's pattern.
    """
    for col in range(len(indptr) - 1):
        b = object_dof[col]
        for k in range(indptr[col], indptr[col + 1]):
            row = indices[k]
            a = object_dof[row]
            if a < 0:
                finger_rows[count] = row
                finger_cols[count] = col
                finger_values[count] = data[k]
                count += 1
            elif b >= 0:
                lo = k_indptr[a]
                hi = k_indptr[a + 1]
                while lo < hi:  # binary search for column b in row a
                    mid = (lo + hi) // 2
                    if k_indices[mid] < b:
                        lo = mid + 1
                    else:
                        hi = mid
                if lo == k_indptr[a + 1] or k_indices[lo] != b:
                    return -1
                k_contact[lo] += data[k]
    return count


@njit(cache=True)
def _stable_order(values, bins, order):
    """``order`` stably re-sorted by ``values[order]`` (integers in [0, bins)): counting sort."""
    start = np.zeros(bins + 1, dtype=np.int64)
    for i in range(len(order)):
        start[values[order[i]] + 1] += 1
    for b in range(bins):
        start[b + 1] += start[b]
    out = np.empty(len(order), dtype=np.int64)
    for i in range(len(order)):
        v = values[order[i]]
        out[start[v]] = order[i]
        start[v] += 1
    return out


@njit(cache=True)
def _closing_row(finger_rows, finger_cols, finger_values, weight, object_dof, columns,
                 border):
    """The closing DOF's row of J^T H J from the finger rows of H (in potential order).

    Writes c into ``border`` (zeros elsewhere) and returns the corner's contact part.
    """
    count = len(finger_rows)
    keys = finger_rows.astype(np.int64) * columns + finger_cols
    # Sorted by (row, column), stably: each entry's potentials stay in their order.
    order = _stable_order(finger_cols, columns, np.arange(count))
    order = _stable_order(finger_rows, columns, order)
    row_s = np.zeros(columns)
    seen = np.zeros(columns, dtype=np.bool_)
    encounter = np.empty(columns, dtype=np.int64)
    encountered = 0
    i = 0
    while i < count:
        key = keys[order[i]]
        value = 0.0
        while i < count and keys[order[i]] == key:
            value += finger_values[order[i]]
            i += 1
        if value == 0.0:
            continue  # the sparse sum of the potentials does not store it
        row = key // columns
        col = key % columns
        row_s[col] += weight[row] * value
        if not seen[col]:
            seen[col] = True
            encounter[encountered] = col
            encountered += 1
    corner = 0.0
    for t in range(encountered - 1, -1, -1):
        col = encounter[t]
        value = row_s[col]
        if value == 0.0:
            continue
        b = object_dof[col]
        if b >= 0:
            border[b] = value
        else:
            corner += value * weight[col]
    return corner


@njit(cache=True)
def _add_contact(elastic, k_contact, upper_positions, data, upper_data):
    """data = elastic + k_contact and its upper triangle into ``upper_data``; False if an
    entry is exactly zero."""
    nonzero = True
    for i in range(len(data)):
        data[i] = elastic[i] + k_contact[i]
        if data[i] == 0.0:
            nonzero = False
    for i in range(len(upper_positions)):
        upper_data[i] = data[upper_positions[i]]
    return nonzero


class NewtonAssembly:
    """Assembles the bordered Newton matrix of one model into a fixed pattern.

    Args:
        elastic: The object's elastic model (its Hessian pattern is the block's).
        kinematic_map: J (3 collision vertex count, 3 vertex_count + 1) CSR, one entry per row:
            1 in an object DOF's column, or the closing DOF's weight.

    Attributes:
        indptr, indices: CSR pattern of the object block K (read-only, shared with ``elastic``).
        upper_positions: Where K's upper triangle sits in its CSR data, in CSR order.
    """

    def __init__(self, elastic: ElasticModel, kinematic_map: sp.csr_matrix):
        self.indptr, self.indices = elastic.hessian_pattern
        m = elastic.dof_count
        self.size = m
        j = sp.csr_matrix(kinematic_map)
        if j.shape[1] != m + 1 or not np.array_equal(np.diff(j.indptr), np.ones(j.shape[0])):
            raise ValueError(f"the kinematic map must have one entry per row and {m + 1} "
                             f"columns, got shape {j.shape}")
        cols = j.indices.astype(np.int64)
        is_object = cols < m
        if not np.all(j.data[is_object] == 1.0):
            raise ValueError("the kinematic map must select object DOFs with weight 1")
        self.object_dof = np.where(is_object, cols, -1)
        self.weight = np.where(is_object, 0.0, j.data)
        rows = np.repeat(np.arange(m), np.diff(self.indptr))
        upper = self.indices >= rows
        self.upper_positions = np.flatnonzero(upper)
        self.upper_indptr = np.zeros(m + 1, dtype=np.int32)
        np.cumsum(np.bincount(rows[upper], minlength=m), out=self.upper_indptr[1:])
        self.upper_indices = np.ascontiguousarray(self.indices[upper], dtype=np.int32)
        for values in (self.object_dof, self.weight, self.upper_positions, self.upper_indptr,
                       self.upper_indices):
            values.flags.writeable = False

    def assemble(self, elastic_data: NDArray[np.float64], closing_diagonal: float,
                 hessians: list[sp.csc_matrix]) -> BorderedMatrix | None:
        """The Newton matrix, or None where the fixed pattern cannot hold it.

        Args:
            elastic_data: E + shift in the block's pattern, shape (nnz,).
            closing_diagonal: shift_s + the drive's stiffness (the corner without contact).
            hessians: The contact Hessians over collision DOFs in the order they are summed
                (:meth:`~softgrasp.sim._ipc.ContactEnergy.derivatives`), each canonical CSC.

        Returns:
            None when a contact entry falls outside the elastic pattern (object self-contact),
            a contact Hessian is not canonical, or an entry of K is exactly zero (the general
            path does not store those, which changes the pattern the factorisation sees).
        """
        k_contact = np.zeros(len(self.indices))
        finger_parts = []
        for h in hessians:
            if not (h.format == "csc" and h.has_canonical_format):
                return None
            size = h.nnz
            rows = np.empty(size, dtype=np.int64)
            cols = np.empty(size, dtype=np.int64)
            values = np.empty(size)
            count = _scatter_hessian(h.indptr, h.indices, h.data, self.object_dof, self.indptr,
                                     self.indices, k_contact, rows, cols, values, 0)
            if count < 0:
                return None
            finger_parts.append((rows[:count], cols[:count], values[:count]))
        data = np.empty(len(self.indices))
        upper_data = np.empty(len(self.upper_positions))
        if not _add_contact(elastic_data, k_contact, self.upper_positions, data, upper_data):
            return None
        border = np.zeros(self.size)
        contact_corner = 0.0
        if finger_parts:
            contact_corner = _closing_row(
                np.concatenate([p[0] for p in finger_parts]),
                np.concatenate([p[1] for p in finger_parts]),
                np.concatenate([p[2] for p in finger_parts]), self.weight, self.object_dof,
                len(self.object_dof), border)
        m = self.size
        block = sp.csr_matrix((data, self.indices, self.indptr), shape=(m, m))
        block.has_sorted_indices = True
        block.has_canonical_format = True
        upper = sp.csr_matrix((upper_data, self.upper_indices, self.upper_indptr), shape=(m, m))
        upper.has_sorted_indices = True
        upper.has_canonical_format = True
        return BorderedMatrix(block, border, closing_diagonal + contact_corner, upper)
