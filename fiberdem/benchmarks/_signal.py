"""Robust extraction of a period from a recorded modal coordinate."""

from __future__ import annotations

import numpy as np

from ..errors import OutputError


def period_from_zero_crossings(t: np.ndarray, q: np.ndarray, min_crossings: int = 3) -> float:
    """Period (s) of a signal ``q(t)`` (arrays of shape (n,)) from its zero crossings.

    Crossing times are found by linear interpolation between the samples that bracket each sign
    change (for a signal odd about its crossings, such as a free Duffing or linear oscillation, the
    interpolation error is third order in the sample interval), and the period is twice the slope of
    a least-squares line through the crossing times against their index, so that a constant bias of
    the crossing times cancels. Raises :class:`~fiberdem.errors.OutputError` with fewer than
    ``min_crossings`` crossings (default 3, two half periods and a check of the line: what two periods,
    the documented minimum ``cycles``, record of a mode started at rest with q(0) = 0 or at its peak).
    """
    q = np.asarray(q, float)
    t = np.asarray(t, float)
    if not np.all(np.isfinite(q)):
        raise OutputError("the modal coordinate holds non-finite values")
    scale = np.abs(q).max()
    if scale == 0:
        raise OutputError("the modal coordinate is identically zero: nothing oscillates")
    s = np.sign(q)
    # treat exact zeros as belonging to the previous sign so that each crossing counts once
    for k in range(1, len(s)):
        if s[k] == 0:
            s[k] = s[k - 1]
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    if len(idx) < min_crossings:
        raise OutputError(f"only {len(idx)} zero crossings of the modal coordinate were recorded "
                          f"(need >= {min_crossings}); run more cycles")
    tc = t[idx] - q[idx] * (t[idx + 1] - t[idx]) / (q[idx + 1] - q[idx])
    slope = np.polyfit(np.arange(len(tc)), tc, 1)[0]
    return float(2.0 * slope)
