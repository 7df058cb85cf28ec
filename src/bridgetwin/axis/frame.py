"""The station / offset / height frame of a bridge axis.

Station ``s`` runs along the axis in plan from its first point, offset ``t`` is the signed
horizontal distance from the axis (right of the direction of travel positive), height ``h``
is the height above the axis (z minus the axis height at that station). A straight bridge
is the special case of a two-point axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment


@dataclass(frozen=True, eq=False)
class AxisFrame:
    """An axis densified to a fixed step, ready for fast frame conversions.

    stations : (K,) float64, metres, increasing
    plan : (K, 2) float64, axis positions in plan
    heights : (K,) float64, axis heights
    tangents : (K, 2) float64, unit tangents in plan
    """

    alignment: Alignment
    stations: np.ndarray
    plan: np.ndarray
    heights: np.ndarray
    tangents: np.ndarray
    tree: cKDTree

    @property
    def length(self) -> float:
        return float(self.stations[-1])

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """(N, 2) unit tangents at stations ``s`` (constant beyond the ends)."""
        s = np.asarray(s, dtype=np.float64)
        angle = np.unwrap(np.arctan2(self.tangents[:, 1], self.tangents[:, 0]))
        a = np.interp(s, self.stations, angle)
        return np.stack([np.cos(a), np.sin(a)], axis=-1)

    def right(self, s: np.ndarray) -> np.ndarray:
        """(N, 2) unit vectors pointing right of the direction of travel."""
        tangent = self.tangent(s)
        return np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)

    def position(self, s: np.ndarray) -> np.ndarray:
        """(N, 3) axis points at stations ``s``; straight extrapolation beyond the ends."""
        s = np.asarray(s, dtype=np.float64)
        x = np.interp(s, self.stations, self.plan[:, 0])
        y = np.interp(s, self.stations, self.plan[:, 1])
        z = np.interp(s, self.stations, self.heights)
        before = s < self.stations[0]
        after = s > self.stations[-1]
        for mask, k in ((before, 0), (after, -1)):
            if mask.any():
                ds = s[mask] - self.stations[k]
                x[mask] = self.plan[k, 0] + ds * self.tangents[k, 0]
                y[mask] = self.plan[k, 1] + ds * self.tangents[k, 1]
                slope = (self.heights[1] - self.heights[0]) / max(self.stations[1], 1e-9)
                if k == -1:
                    slope = (self.heights[-1] - self.heights[-2]) / max(
                        self.stations[-1] - self.stations[-2], 1e-9
                    )
                z[mask] = self.heights[k] + ds * slope
        return np.stack([x, y, z], axis=-1)

    def _plan_angle(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, y (straight extrapolation beyond the ends) and tangent angle at stations s."""
        x = np.interp(s, self.stations, self.plan[:, 0])
        y = np.interp(s, self.stations, self.plan[:, 1])
        angle = np.interp(s, self.stations, np.unwrap(np.arctan2(self.tangents[:, 1], self.tangents[:, 0])))
        for k, outside in ((0, s < self.stations[0]), (-1, s > self.stations[-1])):
            if outside.any():
                ds = s[outside] - self.stations[k]
                x[outside] = self.plan[k, 0] + ds * self.tangents[k, 0]
                y[outside] = self.plan[k, 1] + ds * self.tangents[k, 1]
        return x, y, angle

    def _nearest_node(self, x: np.ndarray, y: np.ndarray, cell: float = 0.5) -> np.ndarray:
        """(N,) index of the axis node nearest to each point's plan cell (``cell`` metres):
        one KD-tree query per occupied cell instead of per point; the refinement in
        :meth:`to_sth` makes up for the cell size."""
        if len(x) < 200_000:
            return self.tree.query(np.column_stack([x, y]), workers=-1)[1]
        i = np.floor((x - x.min()) / cell).astype(np.int64)
        j = np.floor((y - y.min()) / cell).astype(np.int64)
        keys, inverse = np.unique(i * (int(j.max()) + 1) + j, return_inverse=True)
        ci, cj = np.divmod(keys, int(j.max()) + 1)
        centres = np.column_stack([x.min() + (ci + 0.5) * cell, y.min() + (cj + 0.5) * cell])
        return self.tree.query(centres, workers=-1)[1][inverse]

    def to_sth(self, xyz: np.ndarray) -> np.ndarray:
        """(N, 3) station, offset, height of points ``xyz`` (N, 3) in the project CRS.

        Vectorised on separate coordinate arrays (no (N, 2) temporaries) and with a
        parallel KD-tree query, so millions of points take a few seconds.
        """
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        x, y = xyz[:, 0], xyz[:, 1]
        nearest = self._nearest_node(x, y)
        s = (
            self.stations[nearest]
            + (x - self.plan[nearest, 0]) * self.tangents[nearest, 0]
            + (y - self.plan[nearest, 1]) * self.tangents[nearest, 1]
        )
        del nearest
        for _ in range(2):  # refine on the interpolated axis
            px, py, angle = self._plan_angle(s)
            s += (x - px) * np.cos(angle) + (y - py) * np.sin(angle)
        px, py, angle = self._plan_angle(s)
        t = (x - px) * np.sin(angle) - (y - py) * np.cos(angle)
        h = xyz[:, 2] - self.position(s)[:, 2]
        return np.column_stack([s, t, h])

    def from_sth(self, sth: np.ndarray) -> np.ndarray:
        """(N, 3) project coordinates of station/offset/height triples (N, 3)."""
        sth = np.asarray(sth, dtype=np.float64).reshape(-1, 3)
        p = self.position(sth[:, 0])
        r = self.right(sth[:, 0])
        xy = p[:, :2] + sth[:, 1:2] * r
        return np.column_stack([xy, p[:, 2] + sth[:, 2]])


def axis_frame(alignment: Alignment, step: float = 0.5) -> AxisFrame:
    """Densify ``alignment`` every ``step`` metres (in plan) and build its frame.

    step : float, metres, > 0. Finer than the curvature needs is harmless: a radius of
    150 m and a step of 0.5 m put the chord 0.2 mm off the arc.
    """
    if step <= 0:
        raise ParameterError(f"axis step must be > 0 metres, got {step}")
    points = alignment.points
    seg = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    points = points[keep]
    if len(points) < 2:
        raise ParameterError("alignment: all axis points coincide in plan; give at least two")
    cumulative = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1))])
    count = max(int(np.ceil(cumulative[-1] / step)) + 1, 2)
    stations = np.linspace(0.0, cumulative[-1], count)
    plan = np.column_stack(
        [np.interp(stations, cumulative, points[:, 0]), np.interp(stations, cumulative, points[:, 1])]
    )
    heights = np.interp(stations, cumulative, points[:, 2])
    tangents = np.gradient(plan, stations, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    return AxisFrame(alignment, stations, plan, heights, tangents, cKDTree(plan))
