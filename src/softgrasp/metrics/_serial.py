"""Skinny dense linear algebra of the metrics, kept on the calling thread (docs/metrics.md#speed).

numpy's OpenBLAS hands a gemm, gemv or LAPACK call to its worker threads above a size
threshold. For the (row_count, 6) arrays of the metrics the work itself takes microseconds, but
on a loaded 2-core machine waking the workers took 8-24 ms per call (a 2400 x 6 SVD: 8 ms
instead of 0.05 ms; a 48 000 x 6 by 6 x 19 product: 24 ms instead of 1 ms), and the woken
threads then compete with qhull for the cores. The metrics therefore cut tall arrays into row
blocks that stay below the threshold, so no worker is woken, whatever the process's thread
setting:

* products with the facet normals (``gravity._facet_section``) run in blocks of
  :data:`PRODUCT_BLOCK_ROWS` rows (a row of a product depends only on that row);
* :func:`singular_values` reduces a tall matrix to the stacked R factors of its row blocks, whose
  singular values are those of the matrix (X = diag(Q_b) [R_1; R_2; ...] with orthonormal Q_b:
  TSQR).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

PRODUCT_BLOCK_ROWS = 4096
"""Rows per block of a product with a (6, k <= 19) matrix: a 4096 x 6 by 6 x 19 product ran on one
thread, a 16 000-row one woke OpenBLAS's workers (scipy-openblas 0.3.31, measured); 1024-8192 row
blocks ran the facet formulas equally fast (the (block, 16) ratios stay in cache)."""

QR_BLOCK_ROWS = 1024
"""Rows per block of :func:`singular_values`: a 1600 x 6 QR or SVD ran on one thread, a
2000-row one woke the workers (measured)."""


def singular_values(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Singular values of ``x`` (row_count, n), n <= 6, descending, shape (min(row_count, n),).

    Tall matrices are first reduced to the stacked R factors of their row blocks (TSQR), which
    have the same singular values up to round-off.
    """
    while len(x) > QR_BLOCK_ROWS:
        x = np.vstack([np.linalg.qr(x[start:start + QR_BLOCK_ROWS], mode="r")
                       for start in range(0, len(x), QR_BLOCK_ROWS)])
    return np.linalg.svd(x, compute_uv=False)
