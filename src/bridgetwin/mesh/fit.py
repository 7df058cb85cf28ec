"""Fitting a template's cross-section profile to the scanned points.

A template mask is a pixel picture of the section (10 cm or 5 cm pixels): its outline is a
staircase on sloped faces and lies up to a pixel off the true faces. The instance's points,
all projected to (offset ``t``, height ``h``) along the axis, make a dense cross-section of
the faces the scanner saw. Here the template supplies the topology (which faces, in which
order, and the voids no scanner sees, such as the inner cell of a box girder) and the points
supply the geometry: every outline edge with enough points near it is replaced by the line
fitted to them (total least squares, robust to stray points), the corners are where
consecutive lines meet, and an edge whose points bend away from one line (two faces that
the pixel outline merged) is split at the bend. Edges no scanner saw keep the template's
line, so their corners slide along it to meet the fitted neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile, profile_of
from bridgetwin.mesh.sweep import signed_area


@dataclass(frozen=True)
class FitReport:
    """What the fit did to one set of profiles.

    edges : outline edges after fitting (all rings); fitted : those fitted to points
    splits : edges split at a bend of their points
    mean_residual : mean distance of the assigned points to their fitted line, metres
    kept_template : True when the fitted outline was rejected (invalid polygon or area
        changed too much) and the template outline is used unchanged
    """

    edges: int
    fitted: int
    splits: int
    mean_residual: float
    kept_template: bool

    def describe(self) -> str:
        if self.kept_template:
            return "template outline kept (the fitted one was not a valid section)"
        return f"{self.fitted} of {self.edges} edges fitted to the points, {self.splits} split"


def _nearest_segment(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, chunk: int = 4096
) -> tuple[np.ndarray, np.ndarray]:
    """Index (N,) int64 of the nearest of the segments a (E, 2) -> b (E, 2) to each point
    (N, 2), and the distance to it (N,) float64, metres; ``chunk`` points at a time."""
    d = b - a
    length2 = np.maximum(np.einsum("ej,ej->e", d, d), 1e-18)
    index = np.empty(len(points), dtype=np.int64)
    distance = np.empty(len(points), dtype=np.float64)
    for start in range(0, len(points), chunk):
        rel = points[start : start + chunk, None, :] - a[None, :, :]
        u = np.clip(np.einsum("nej,ej->ne", rel, d) / length2, 0.0, 1.0)
        off = rel - u[..., None] * d[None, :, :]
        squared = np.einsum("nej,nej->ne", off, off)
        nearest = np.argmin(squared, axis=1)
        index[start : start + chunk] = nearest
        distance[start : start + chunk] = np.sqrt(squared[np.arange(len(nearest)), nearest])
    return index, distance


def _fit_line(q: np.ndarray, rounds: int = 3, floor: float = 1e-4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robust total-least-squares line of points q (M, 2): centre (2,), unit direction (2,),
    inlier mask (M,). Points beyond 3 robust sigmas of the residual are dropped each round."""
    keep = np.ones(len(q), dtype=bool)
    for _ in range(rounds):
        c = q[keep].mean(axis=0)
        d = q[keep] - c
        _, vectors = np.linalg.eigh(np.einsum("ni,nj->ij", d, d))
        normal = vectors[:, 0]
        r = (q - c) @ normal
        sigma = 1.4826 * np.median(np.abs(r[keep])) + floor
        new = np.abs(r) <= 3.0 * sigma
        if new.sum() < 2 or np.array_equal(new, keep):
            break
        keep = new
    return c, vectors[:, 1], keep


def _covered_length(along: np.ndarray, step: float, min_points: int = 3) -> float:
    """Metres of a line that points at ``along`` (M,) metres cover: ``step`` long pieces
    holding at least ``min_points`` of them. The faces meeting an edge at its two ends
    (a box girder's cantilever tip, a kerb lent to it) put points at its ends and a few
    stray ones between: their spread is the edge's length, their cover a few pieces."""
    _, counts = np.unique(np.floor(along / step), return_counts=True)
    return float(np.count_nonzero(counts >= min_points)) * step


def _edge_line(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The line through segment a -> b: point (2,) and unit direction (2,)."""
    return a, (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)


def _meet(c1, d1, c2, d2, old: np.ndarray, min_sin: float, max_move: float) -> np.ndarray:
    """Where lines (c1, d1) and (c2, d2) meet; for nearly parallel lines, or a meeting point
    farther than ``max_move`` from ``old``, the mean of old's projections onto both."""
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) >= min_sin:
        w = c2 - c1
        point = c1 + d1 * (w[0] * d2[1] - w[1] * d2[0]) / cross
        if np.linalg.norm(point - old) <= max_move:
            return point
    p1 = c1 + d1 * float((old - c1) @ d1)
    p2 = c2 + d2 * float((old - c2) @ d2)
    return 0.5 * (p1 + p2)


def _bend(q: np.ndarray, c: np.ndarray, d: np.ndarray, bins: int, tolerance: float) -> np.ndarray | None:
    """The point (2,) where the points q (M, 2) of one fitted line bend away from it most,
    if the binned median residual there exceeds ``tolerance`` metres; else None."""
    normal = np.array([-d[1], d[0]])
    u = (q - c) @ d
    r = (q - c) @ normal
    edges = np.linspace(u.min(), u.max(), bins + 1)
    index = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, bins - 1)
    best, where = tolerance, None
    for k in range(1, bins - 1):  # a bend in an end bin is a corner effect, not a face
        inside = index == k
        if inside.sum() < 5:
            continue
        median = float(np.median(r[inside]))
        if abs(median) > best:
            best, where = abs(median), c + d * float(np.median(u[inside])) + normal * median
    return where


def fit_profiles_to_points(
    profiles: list[Profile], th: np.ndarray, pixel_size: float, config: MeshConfig = MeshConfig(),
    exact: bool = False,
) -> tuple[list[Profile], FitReport]:
    """The template ``profiles`` with their outline edges fitted to the points.

    profiles : template profiles in the axis frame (t, h), metres
    th : (N, 2) float64, (t, h) metres, the instance's points projected along the axis
    pixel_size : the template's pixel, metres; the staircase tolerance and the band within
        which points count as lying on an edge are multiples of it (``fit_*`` of MeshConfig)
    exact : the profiles are the exact design section, not a traced mask: no staircase
        to simplify and no merged faces to split, so the edges are only moved onto their
        points (splitting one at a bend of points another element lent it takes a piece
        out of a guardrail)
    Returns the fitted profiles (the template ones where the fit fails) and a report.
    """
    import shapely
    from shapely.geometry import Polygon

    rng = np.random.default_rng(0)
    th = np.asarray(th, dtype=np.float64)
    if len(th) > config.fit.fit_sample:
        th = th[rng.choice(len(th), config.fit.fit_sample, replace=False)]
    band = config.fit.fit_band_pixels * pixel_size
    min_sin = np.sin(np.radians(config.fit.fit_min_corner_deg))
    max_sin = np.sin(np.radians(config.fit.fit_max_turn_deg))

    rings: list[np.ndarray] = []
    owner: list[int] = []  # the profile each ring belongs to
    tolerance = config.fit.fit_simplify_pixels * pixel_size
    for i, profile in enumerate(profiles):
        for ring in [profile.outer, *profile.holes]:
            ring = np.asarray(ring, dtype=np.float64)
            seen = _nearest_segment(th, ring, np.roll(ring, -1, axis=0))[1] <= band
            if seen.sum() >= config.fit.fit_min_points and not exact:
                # only rings with points on them lose their pixel staircases; a ring no
                # scanner saw (a void) keeps the template's outline exactly
                simple = np.asarray(shapely.LinearRing(ring).simplify(tolerance).coords)[:-1]
                ring = simple if len(simple) >= 3 and abs(signed_area(simple)) > 0 else ring
            rings.append(ring.copy())
            owner.append(i)

    splits_done, residuals, fitted_count = 0, [], 0
    for iteration in range(config.fit.fit_iterations):
        last = iteration == config.fit.fit_iterations - 1
        a = np.concatenate(rings)
        b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
        nearest, distance = _nearest_segment(th, a, b)
        near = distance <= band
        lines: list[tuple[np.ndarray, np.ndarray] | None] = []
        bends: list[np.ndarray | None] = []
        residuals, fitted_count = [], 0
        counts = np.bincount(nearest[near], minlength=len(a))
        lengths = np.maximum(np.linalg.norm(b - a, axis=1), 1e-12)
        with_points = counts >= config.fit.fit_min_points
        density = counts / lengths
        sparse = density < config.fit.fit_min_density * (np.median(density[with_points]) if with_points.any() else 0.0)
        for e in range(len(a)):
            q = th[near & (nearest == e)]
            template_d = (b[e] - a[e]) / lengths[e]
            length = float(lengths[e])
            line, bend = None, None
            if len(q) >= config.fit.fit_min_points and not sparse[e]:
                c, d, keep = _fit_line(q)
                span = _covered_length((q[keep] - c) @ d, pixel_size)
                turn = abs(d[0] * template_d[1] - d[1] * template_d[0])
                if keep.sum() >= config.fit.fit_min_points and turn <= max_sin and span >= min(
                    config.fit.fit_min_extent * length, config.fit.fit_min_span
                ):
                    d = d if d @ template_d >= 0 else -d
                    line = (c, d)
                    normal = np.array([-d[1], d[0]])
                    residuals.append(np.abs((q[keep] - c) @ normal))
                    fitted_count += 1
                    if not last and not exact:
                        bend = _bend(q[keep], c, d, config.fit.fit_split_bins, config.fit.fit_split_tolerance)
            lines.append(line)
            bends.append(bend)
        unseen = [None if line is not None else _edge_line(a[e], b[e]) for e, line in enumerate(lines)]
        new_rings, start = [], 0
        for ring in rings:
            n = len(ring)
            out = []
            for j in range(n):
                e_prev, e_next = start + (j - 1) % n, start + j
                if lines[e_prev] is None and lines[e_next] is None:
                    out.append(ring[j])
                else:
                    lp = lines[e_prev] or unseen[e_prev]
                    ln = lines[e_next] or unseen[e_next]
                    out.append(_meet(lp[0], lp[1], ln[0], ln[1], ring[j], min_sin, 2.0 * band))
            with_bends = []
            for j in range(n):  # a bend goes between the two corners of its edge
                with_bends.append(out[j])
                if bends[start + j] is not None and n < config.fit.fit_max_vertices:
                    with_bends.append(bends[start + j])
                    splits_done += 1
            new_rings.append(np.asarray(with_bends))
            start += n
        rings = new_rings

    fitted: list[Profile] = []
    kept_template = False
    for i, profile in enumerate(profiles):
        own = [r for r, p in zip(rings, owner) if p == i]
        polygon = Polygon(own[0], own[1:])
        template_area = profile.area
        if (
            not polygon.is_valid
            or polygon.area <= 0
            or abs(polygon.area - template_area) > config.fit.fit_max_area_change * template_area
        ):
            kept_template = True
            fitted.append(profile)
            continue
        fitted.append(profile_of(shapely.set_precision(polygon, 0.0)))
    residual = float(np.concatenate(residuals).mean()) if residuals else float("nan")
    report = FitReport(int(sum(len(r) for r in rings)), fitted_count, splits_done, residual, kept_template)
    return fitted, report
