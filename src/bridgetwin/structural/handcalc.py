"""Hand models to check the frame analysis against: a continuous beam on rigid supports
(Clapeyron's three-moment equation), with overhangs.

Example::

    continuous_beam([40.0, 40.0], w=10e3).support_moments   # [0, -2.0e6, 0]  (-w L^2 / 8)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContinuousBeam:
    """A prismatic continuous beam under a uniform load w (N/m, downward).

    spans : (K,) span lengths, m
    support_moments : (K+1,) bending moments over the supports, N m (hogging negative)
    mid_moments : (K,) moments at mid-span, N m (sagging positive)
    reactions : (K+1,) support reactions, N (upward positive)
    """

    spans: np.ndarray
    support_moments: np.ndarray
    mid_moments: np.ndarray
    reactions: np.ndarray


def continuous_beam(spans, w: float, overhangs: tuple[float, float] = (0.0, 0.0)) -> ContinuousBeam:
    """Solve the three-moment equations M[i-1] L[i] + 2 M[i] (L[i] + L[i+1]) + M[i+1] L[i+1]
    = -w (L[i]^3 + L[i+1]^3) / 4 for the interior support moments; the end moments are
    those of the overhangs (-w a^2 / 2)."""
    spans = np.asarray(spans, dtype=float)
    k = len(spans)
    moments = np.zeros(k + 1)
    moments[0] = -w * overhangs[0] ** 2 / 2
    moments[-1] = -w * overhangs[1] ** 2 / 2
    if k > 1:
        a = np.zeros((k - 1, k - 1))
        b = np.zeros(k - 1)
        for i in range(1, k):
            left, right = spans[i - 1], spans[i]
            row = i - 1
            a[row, row] = 2 * (left + right)
            b[row] = -w * (left**3 + right**3) / 4
            if row > 0:
                a[row, row - 1] = left
            else:
                b[row] -= moments[0] * left
            if row < k - 2:
                a[row, row + 1] = right
            else:
                b[row] -= moments[-1] * right
        moments[1:-1] = np.linalg.solve(a, b)
    mid = w * spans**2 / 8 + 0.5 * (moments[:-1] + moments[1:])
    reactions = np.zeros(k + 1)
    for i, length in enumerate(spans):
        shear_left = w * length / 2 + (moments[i + 1] - moments[i]) / length
        reactions[i] += shear_left
        reactions[i + 1] += w * length - shear_left
    reactions[0] += w * overhangs[0]
    reactions[-1] += w * overhangs[1]
    return ContinuousBeam(spans, moments, mid, reactions)
