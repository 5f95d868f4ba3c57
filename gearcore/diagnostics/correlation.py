"""Pearson's correlation coefficient, the likeness measure of the readout and of the paper's claims.

One function for both: the dashboard's readout of r(K_d, Δa) over the shown window
(`gearcore.plotting.frames.frame`) and the numbers docs/paper.md quotes (`gearcore.studies.paper`),
so the two always agree.
"""

import math

import numpy as np
from numba import njit

__all__ = ["pearson"]


@njit(cache=True, nogil=True)
def _pearson(a, b):
    # one pass over the common finite samples: sums of a, b and their products, centred on
    # the first such sample (no cancellation for signals far from zero)
    n = 0
    a0 = b0 = 0.0
    sa = sb = saa = sbb = sab = 0.0
    for k in range(a.size):
        x, y = a[k], b[k]
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        if n == 0:
            a0, b0 = x, y
        x -= a0
        y -= b0
        n += 1
        sa += x
        sb += y
        saa += x * x
        sbb += y * y
        sab += x * y
    if n < 3:
        return math.nan
    cov = sab - sa * sb / n
    va = saa - sa * sa / n
    vb = sbb - sb * sb / n
    if not (va > 0.0 and vb > 0.0):
        return math.nan
    return cov / math.sqrt(va * vb)


def pearson(a, b):
    """Pearson correlation coefficient of two signals over their common finite samples. [-]

    ``r = sum(x*y)/sqrt(sum(x^2)*sum(y^2))`` with x, y the samples less their means, over
    the samples where both are finite; NaN with fewer than 3 such samples or when either
    signal is constant there.

    Parameters
    ----------
    a, b : array_like
        Two signals of the same shape.

    Returns
    -------
    r : float
        [-], from -1 to 1.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"pearson: arrays of different lengths ({a.size} and {b.size}).")
    return float(_pearson(a.ravel(), b.ravel()))
