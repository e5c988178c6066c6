"""Small helpers for arrays with a leading vessel axis."""

from __future__ import annotations

import numpy as np


def frozen_batch3(*values) -> list[np.ndarray]:
    """Read-only float arrays of shape (N, 3), broadcast to a common N.

    Each value may be a scalar, a (3,) vector or an (N, 3) array.
    """
    arrs = [np.array(v, dtype=float) for v in values]
    arrs = [np.broadcast_to(a, (3,))[None] if a.ndim < 2 else a for a in arrs]
    n = max(a.shape[0] for a in arrs)
    out = []
    for a in arrs:
        a = np.broadcast_to(a, (n, 3)).copy()
        a.flags.writeable = False
        out.append(a)
    return out
