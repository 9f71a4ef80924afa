"""Small array helpers shared by every layer."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray


def readonly(values: ArrayLike, dtype: DTypeLike | None = None) -> NDArray:
    """A C-ordered copy of ``values`` (as ``dtype``) that cannot be written to."""
    out = np.array(values, dtype=dtype, order="C", copy=True)
    out.flags.writeable = False
    return out
