"""An alignment layout (lines, circular arcs, constant gradients, parabolic vertical
curves) fitted to the bridge axis polyline, for IfcAlignment.

The axis of ``segment`` is a polyline, noisy when it was estimated from the cloud. The
layout keeps what a designer would have drawn:

- horizontal: the heading is continuous and piecewise linear in the station, so every
  piece is a LINE (constant heading) or a CIRCULARARC (constant curvature), joined with a
  common tangent;
- vertical: the gradient is continuous and piecewise linear in the station, so every
  piece is a CONSTANTGRADIENT or a PARABOLICARC.

Pieces are split where the fit is worst until every axis point lies within the
tolerance of the layout (or the piece count reaches its limit), then pieces whose
curvature changes the position by less than half the tolerance become lines (constant
gradients) and neighbouring lines merge. All lengths in metres, angles in radians,
frame: the model's local coordinates (project CRS minus the local origin).

Example::

    from bridgetwin.model.layout import fit_layout
    layout = fit_layout(axis_points_local, tolerance=0.05)
    [s.kind for s in layout.horizontal]   # ['LINE', 'CIRCULARARC', ...]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.errors import AxisError

#: curvature below which a fitted piece is a line whatever its length, 1/m
_STRAIGHT = 1e-7


@dataclass(frozen=True)
class HorizontalSegment:
    """One piece of the horizontal layout.

    kind : "LINE" or "CIRCULARARC"
    start : (x, y) metres, local frame
    direction : heading at the start, radians from +x, counter-clockwise
    curvature : 1/m, positive turning left (counter-clockwise), 0 for a line
    length : metres along the curve
    """

    kind: str
    start: tuple[float, float]
    direction: float
    curvature: float
    length: float

    @property
    def radius(self) -> float:
        """Signed radius, metres (IFC: positive counter-clockwise); 0 for a line."""
        return 0.0 if self.curvature == 0.0 else 1.0 / self.curvature

    def point(self, u: np.ndarray) -> np.ndarray:
        """(N, 2) positions at distances ``u`` (N,) from the start of the piece."""
        return _arc_points(np.asarray(self.start), self.direction, self.curvature, np.asarray(u, dtype=np.float64))

    @property
    def end(self) -> tuple[np.ndarray, float]:
        """(end point (2,), end heading)."""
        return self.point(np.array([self.length]))[0], self.direction + self.curvature * self.length


@dataclass(frozen=True)
class VerticalSegment:
    """One piece of the vertical layout.

    kind : "CONSTANTGRADIENT" or "PARABOLICARC"
    start : station of its start (distance along the horizontal layout), metres
    length : horizontal length, metres
    start_height : height at the start, metres, local frame
    start_gradient, end_gradient : dz/ds at both ends (dimensionless)
    """

    kind: str
    start: float
    length: float
    start_height: float
    start_gradient: float
    end_gradient: float

    @property
    def radius(self) -> float | None:
        """The parabola's "radius" L / (g1 - g0) (IFC RadiusOfCurvature, positive for a
        crest... sag sign as IFC: positive when the gradient increases), None for a line."""
        change = self.end_gradient - self.start_gradient
        return None if change == 0.0 else self.length / change

    def height(self, u: np.ndarray) -> np.ndarray:
        """(N,) heights at distances ``u`` from the start of the piece."""
        u = np.asarray(u, dtype=np.float64)
        rate = (self.end_gradient - self.start_gradient) / self.length if self.length > 0 else 0.0
        return self.start_height + self.start_gradient * u + 0.5 * rate * u * u


@dataclass(frozen=True)
class Layout:
    """A fitted alignment layout.

    horizontal : the horizontal pieces, in order (without IFC's closing zero-length one)
    vertical : the vertical pieces, in order, covering [0, length]
    length : horizontal length, metres
    plan_deviation : largest plan distance of an axis point from the layout, metres
    height_deviation : largest height difference of an axis point from the layout, metres
    start_station : station at the start of the layout (distance along 0), metres: the
        axis's first point has station 0, so a layout carried on before it starts below 0
    """

    horizontal: tuple[HorizontalSegment, ...]
    vertical: tuple[VerticalSegment, ...]
    length: float
    plan_deviation: float
    height_deviation: float
    start_station: float = 0.0

    def plan(self, s: np.ndarray) -> np.ndarray:
        """(N, 2) positions at stations ``s`` (clamped to the layout)."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        starts = np.cumsum([0.0] + [seg.length for seg in self.horizontal[:-1]])
        index = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(self.horizontal) - 1)
        out = np.empty((len(s), 2))
        for k, seg in enumerate(self.horizontal):
            mask = index == k
            if mask.any():
                out[mask] = seg.point(s[mask] - starts[k])
        return out

    def height(self, s: np.ndarray) -> np.ndarray:
        """(N,) heights at stations ``s`` (clamped to the layout)."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        starts = np.array([seg.start for seg in self.vertical])
        index = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(self.vertical) - 1)
        out = np.empty(len(s))
        for k, seg in enumerate(self.vertical):
            mask = index == k
            if mask.any():
                out[mask] = seg.height(s[mask] - seg.start)
        return out

    def polyline(self, step: float = 0.5) -> np.ndarray:
        """(K, 3) points of the layout every ``step`` metres (and at its end)."""
        s = np.unique(np.append(np.arange(0.0, self.length, step), self.length))
        return np.column_stack([self.plan(s), self.height(s)])


def extend_layout(layout: Layout, before: float, after: float) -> Layout:
    """``layout`` carried on along its end tangents (a LINE and a CONSTANTGRADIENT) by
    ``before`` metres before its start and ``after`` metres after its end; the station
    of its old start stays what it was (``start_station`` drops by ``before``)."""
    horizontal = list(layout.horizontal)
    vertical = list(layout.vertical)
    if before > 0:
        first = horizontal[0]
        tangent = np.array([np.cos(first.direction), np.sin(first.direction)])
        start = np.asarray(first.start) - before * tangent
        horizontal.insert(0, HorizontalSegment("LINE", (float(start[0]), float(start[1])), first.direction, 0.0, before))
        v0 = vertical[0]
        vertical = [VerticalSegment(s.kind, s.start + before, s.length, s.start_height, s.start_gradient, s.end_gradient)
                    for s in vertical]
        vertical.insert(0, VerticalSegment("CONSTANTGRADIENT", 0.0, before, v0.start_height - v0.start_gradient * before,
                                           v0.start_gradient, v0.start_gradient))
    if after > 0:
        end, heading = horizontal[-1].end
        horizontal.append(HorizontalSegment("LINE", (float(end[0]), float(end[1])), float(heading), 0.0, after))
        last = vertical[-1]
        height = float(last.height(np.array([last.length]))[0])
        vertical.append(VerticalSegment("CONSTANTGRADIENT", last.start + last.length, after, height,
                                        last.end_gradient, last.end_gradient))
    return Layout(tuple(horizontal), tuple(vertical), layout.length + max(before, 0.0) + max(after, 0.0),
                  layout.plan_deviation, layout.height_deviation, layout.start_station - max(before, 0.0))


def _arc_points(start: np.ndarray, heading: float, curvature: float, u: np.ndarray) -> np.ndarray:
    if abs(curvature) < 1e-12:
        return start + np.column_stack([np.cos(heading) * u, np.sin(heading) * u])
    angle = heading + curvature * u
    return start + np.column_stack(
        [(np.sin(angle) - np.sin(heading)) / curvature, -(np.cos(angle) - np.cos(heading)) / curvature]
    )


def fit_layout(points: np.ndarray, tolerance: float = 0.05, max_pieces: int = 40) -> Layout:
    """The layout of the axis polyline ``points``.

    points : (M, 3) float64, metres, local frame; at least 2 points apart in plan
    tolerance : wanted largest deviation of an axis point from the layout, metres
    max_pieces : most pieces per layout (a noisy axis stops there and reports its deviation)
    Raises :class:`AxisError` when the polyline has no length in plan.
    """
    points = np.asarray(points, dtype=np.float64)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1) > 1e-9])
    points = points[keep]
    if len(points) < 2:
        raise AxisError("alignment: the axis has no length in plan; give an axis of at least two distinct points")
    stations = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1))])
    horizontal, plan_dev = _fit_horizontal(points[:, :2], stations, tolerance, max_pieces)
    length = float(sum(seg.length for seg in horizontal))
    # heights against the fitted layout's own stations, so vertical and horizontal agree
    scale = length / stations[-1]
    vertical, height_dev = _fit_vertical(stations * scale, points[:, 2], tolerance, max_pieces)
    return Layout(tuple(horizontal), tuple(vertical), length, plan_dev, height_dev)


# --- horizontal ---------------------------------------------------------------------------


def _chain(start: np.ndarray, heading: float, curvatures: np.ndarray, breaks: np.ndarray) -> list[HorizontalSegment]:
    segments = []
    point, direction = np.asarray(start, dtype=np.float64), float(heading)
    for k, curvature in enumerate(curvatures):
        length = float(breaks[k + 1] - breaks[k])
        kind = "LINE" if curvature == 0.0 else "CIRCULARARC"
        segment = HorizontalSegment(kind, (float(point[0]), float(point[1])), direction, float(curvature), length)
        segments.append(segment)
        point, direction = segment.end
    return segments


def _evaluate(segments: list[HorizontalSegment], breaks: np.ndarray, s: np.ndarray) -> np.ndarray:
    index = np.clip(np.searchsorted(breaks, s, side="right") - 1, 0, len(segments) - 1)
    out = np.empty((len(s), 2))
    for k, seg in enumerate(segments):
        mask = index == k
        if mask.any():
            out[mask] = seg.point(s[mask] - breaks[k])
    return out


def _plan_distance(segments: list[HorizontalSegment], breaks: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(M,) distance of each point to the layout (densified every 0.05 m)."""
    from scipy.spatial import cKDTree

    dense = np.unique(np.append(np.arange(0.0, breaks[-1], 0.05), breaks[-1]))
    tree = cKDTree(_evaluate(segments, breaks, dense))
    return tree.query(xy)[0]


def _fit_pieces(xy, s, breaks, fixed_straight, guess):
    """Least-squares start point, heading and curvatures for fixed break stations."""
    from scipy.optimize import least_squares

    free = ~fixed_straight
    scale = max(float(s[-1]), 1.0)

    def unpack(params):
        curvatures = np.zeros(len(breaks) - 1)
        curvatures[free] = params[3:] / scale
        return params[:2], params[2], curvatures

    def residuals(params):
        start, heading, curvatures = unpack(params)
        return (_evaluate(_chain(start, heading, curvatures, breaks), breaks, s) - xy).ravel()

    start, heading, curvatures = guess
    x0 = np.concatenate([start, [heading], curvatures[free] * scale])
    result = least_squares(residuals, x0, method="lm" if len(x0) <= 2 * len(s) else "trf")
    start, heading, curvatures = unpack(result.x)
    curvatures[np.abs(curvatures) < _STRAIGHT] = 0.0
    return start, heading, curvatures


def _guess(xy, s, breaks):
    """Start point, heading and per-piece curvature from the polyline's headings."""
    d = np.diff(xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    mid = (s[1:] + s[:-1]) / 2
    curvatures = []
    for a, b in zip(breaks[:-1], breaks[1:]):
        inside = (mid >= a) & (mid <= b)
        if inside.sum() >= 2:
            curvatures.append(np.polyfit(mid[inside], heading[inside], 1)[0])
        else:
            curvatures.append(0.0)
    first = mid <= breaks[1]
    head0 = np.polyval(np.polyfit(mid[first], heading[first], 1), 0.0) if first.sum() >= 2 else heading[0]
    return xy[0].copy(), float(head0), np.asarray(curvatures, dtype=np.float64)


def _fit_horizontal(xy, s, tolerance, max_pieces):
    breaks = np.array([0.0, s[-1]])
    fit = _fit_pieces(xy, s, breaks, np.zeros(1, dtype=bool), _guess(xy, s, breaks))
    distance = _plan_distance(_chain(*fit, breaks), breaks, xy)
    step = max(float(np.diff(s).max()), 1e-3)
    while distance.max() > tolerance and len(breaks) - 1 < max_pieces:
        worst = s[int(np.argmax(distance))]
        k = int(np.clip(np.searchsorted(breaks, worst, side="right") - 1, 0, len(breaks) - 2))
        a, b = breaks[k], breaks[k + 1]
        if b - a < 4.0 * step:
            break  # pieces shorter than a few axis steps only follow the noise
        cut = worst if min(worst - a, b - worst) > 0.2 * (b - a) else (a + b) / 2
        start, heading, curvatures = fit
        # the two halves start as the piece they split, so the fit can only improve
        guess = (start, heading, np.insert(curvatures, k, curvatures[k]))
        breaks = np.insert(breaks, k + 1, cut)
        fit = _fit_pieces(xy, s, breaks, np.zeros(len(breaks) - 1, dtype=bool), guess)
        distance = _plan_distance(_chain(*fit, breaks), breaks, xy)
    # a piece whose arc moves the position by less than half the tolerance is a line,
    # unless making it one moves the layout further from the axis than the tolerance
    start, heading, curvatures = fit
    straight = np.abs(curvatures) * np.diff(breaks) ** 2 / 8.0 < tolerance / 2.0
    if straight.any() and not straight.all() or (straight.all() and np.any(curvatures != 0.0)):
        lined = _fit_pieces(xy, s, breaks, straight, (start, heading, np.where(straight, 0.0, curvatures)))
        lined_distance = _plan_distance(_chain(*lined, breaks), breaks, xy)
        if lined_distance.max() <= max(tolerance, distance.max()):
            fit, distance = lined, lined_distance
    start, heading, curvatures = fit
    breaks, curvatures = _merge_lines(breaks, curvatures)
    segments = _chain(start, heading, curvatures, breaks)
    return segments, float(_plan_distance(segments, breaks, xy).max())


def _merge_lines(breaks: np.ndarray, curvatures: np.ndarray):
    keep = [0]
    for k in range(1, len(curvatures)):
        if not (curvatures[k] == 0.0 and curvatures[k - 1] == 0.0):
            keep.append(k)
    new_breaks = np.append(breaks[keep], breaks[-1])
    return new_breaks, curvatures[keep]


# --- vertical -----------------------------------------------------------------------------


def _vertical_basis(s: np.ndarray, breaks: np.ndarray, curved: np.ndarray) -> np.ndarray:
    """(M, 2 + C) design matrix: height, gradient, and one column per curved piece (its
    change of gradient, spread linearly over the piece)."""
    columns = [np.ones_like(s), s]
    for k in np.flatnonzero(curved):
        a, b = breaks[k], breaks[k + 1]
        inside = np.clip(s - a, 0.0, b - a)
        columns.append(inside**2 / (2.0 * (b - a)) + np.clip(s - b, 0.0, None))
    return np.column_stack(columns)


def _vertical_segments(params, breaks, curved) -> list[VerticalSegment]:
    height, gradient = float(params[0]), float(params[1])
    changes = np.zeros(len(breaks) - 1)
    changes[curved] = params[2:]
    segments = []
    for k, change in enumerate(changes):
        length = float(breaks[k + 1] - breaks[k])
        end_gradient = gradient + float(change)
        kind = "CONSTANTGRADIENT" if change == 0.0 else "PARABOLICARC"
        segments.append(VerticalSegment(kind, float(breaks[k]), length, height, gradient, end_gradient))
        height = height + 0.5 * (gradient + end_gradient) * length
        gradient = end_gradient
    return segments


def _fit_vertical(s, z, tolerance, max_pieces):
    def solve(breaks, curved):
        basis = _vertical_basis(s, breaks, curved)
        params = np.linalg.lstsq(basis, z, rcond=None)[0]
        return params, np.abs(basis @ params - z)

    breaks = np.array([0.0, s[-1]])
    curved = np.zeros(1, dtype=bool)
    params, error = solve(breaks, curved)
    step = max(np.diff(s).max(), 1e-3)
    while error.max() > tolerance and len(breaks) - 1 < max_pieces:
        worst = s[int(np.argmax(error))]
        # a vertical curve around the worst point: the pieces either side of it curve
        k = int(np.clip(np.searchsorted(breaks, worst, side="right") - 1, 0, len(breaks) - 2))
        a, b = breaks[k], breaks[k + 1]
        if b - a < 4.0 * step:
            break
        cut = worst if min(worst - a, b - worst) > 0.2 * (b - a) else (a + b) / 2
        breaks = np.sort(np.append(breaks, cut))
        curved = np.ones(len(breaks) - 1, dtype=bool)
        params, error = solve(breaks, curved)
    if curved.any():
        # a vertical curve that moves the height by less than half the tolerance is a
        # constant gradient, unless that moves the layout beyond the tolerance
        changes = np.zeros(len(breaks) - 1)
        changes[curved] = params[2:]
        kept = np.abs(changes) * np.diff(breaks) / 8.0 >= tolerance / 2.0
        kept_params, kept_error = solve(breaks, kept)
        if kept_error.max() <= max(tolerance, error.max()):
            curved, params, error = kept, kept_params, kept_error
    segments = _vertical_segments(params, breaks, curved)
    return _merge_gradients(segments), float(error.max())


def _merge_gradients(segments: list[VerticalSegment]) -> list[VerticalSegment]:
    merged = [segments[0]]
    for seg in segments[1:]:
        last = merged[-1]
        if (
            seg.kind == last.kind == "CONSTANTGRADIENT"
            and abs(seg.start_gradient - last.end_gradient) < 1e-12
        ):
            merged[-1] = VerticalSegment(
                last.kind, last.start, last.length + seg.length, last.start_height, last.start_gradient, last.end_gradient
            )
        else:
            merged.append(seg)
    return merged
