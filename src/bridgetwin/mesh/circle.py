"""Round profiles: a circle fitted to the points of an element whose template is a disk.

A drain pipe is a few template pixels across, so its mask is a coarse, grown disk whose
polygon misses the pipe's area by a tenth or more, and the occupancy of its points fills
in around the scanned arc. The scanned points lie on the pipe's circle, though: a circle
fitted to them in the profile plane (offset ``t``, height ``h``) gives the section.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import Template
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile


@dataclass(frozen=True)
class CircleFit:
    """A circle in the profile plane.

    centre : (2,) float64, (t, h) metres, axis frame; radius : metres
    inliers : (N,) bool, the points within ``circle_band`` of the circle
    rms : root mean square distance of the inliers to the circle, metres
    """

    centre: np.ndarray
    radius: float
    inliers: np.ndarray
    rms: float


def mask_is_disk(mask: np.ndarray, config: MeshConfig = MeshConfig()) -> bool:
    """Whether a template mask (H, W) bool is a disk: as wide as high (within a pixel)
    and its pixels overlap the inscribed disk of its bounding box by at least
    ``disk_min_iou`` (intersection over union); masks under ``disk_min_pixels`` across
    are too coarse to tell and are not disks."""
    rows, cols = np.nonzero(np.asarray(mask, dtype=bool))
    if len(rows) == 0:
        return False
    height, width = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    if min(height, width) < config.circle.disk_min_pixels or abs(int(height) - int(width)) > 1:
        return False
    r, c = np.mgrid[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    centre_r, centre_c = rows.min() + height / 2 - 0.5, cols.min() + width / 2 - 0.5
    radius = (height + width) / 4
    disk = (r - centre_r) ** 2 + (c - centre_c) ** 2 <= radius**2
    own = np.asarray(mask, dtype=bool)[r, c]
    iou = np.count_nonzero(disk & own) / max(np.count_nonzero(disk | own), 1)
    return bool(iou >= config.circle.disk_min_iou)


def template_disk(template: Template, anchor=None) -> tuple[np.ndarray, float]:
    """Centre (2,) (t, h) metres and radius (metres) of a disk template's mask, placed at
    ``anchor`` (the template's top-left corner where it matched; default its design anchor)."""
    anchor = template.anchor if anchor is None else anchor
    if anchor is None:
        raise MeshError(f"sweep: template {template.name} has no anchor (t, h); add it to its JSON sidecar")
    rows, cols = np.nonzero(template.mask)
    px = template.pixel_size
    t = anchor[0] + (0.5 * (cols.min() + cols.max()) + 0.5) * px
    h = anchor[1] - (0.5 * (rows.min() + rows.max()) + 0.5) * px
    return np.array([t, h]), float(np.sqrt(len(rows) / np.pi) * px)


def _circles_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (K, 2) and radii (K,) of the circles through point triples (K, 2) each;
    collinear triples get an infinite radius."""
    ax, ay, bx, by, cx, cy = a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1]
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    safe = np.where(np.abs(d) < 1e-12, np.nan, d)
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / safe
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / safe
    centre = np.column_stack([ux, uy])
    radius = np.hypot(ax - ux, ay - uy)
    return centre, np.where(np.isfinite(radius), radius, np.inf)


def fit_circle(points: np.ndarray, centre: np.ndarray, radius: float, config: MeshConfig = MeshConfig()) -> CircleFit:
    """A circle fitted to the (N, 2) (t, h) points near a first guess (``centre``, ``radius``).

    Only points within ``circle_search`` radii of the guess are used (points of other
    elements farther away are ignored). Of ``circle_trials`` circles through three random
    points (RANSAC), with a radius within [``circle_min_scale``, ``circle_max_scale``]
    times the guess, the one with most points within ``circle_band`` wins, so points of a
    neighbouring face nearby do not pull it; it is then refined by least squares on those
    points. Raises :class:`MeshError` when fewer than ``circle_min_points`` points support
    the circle.
    """
    from scipy.optimize import least_squares

    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    near = np.flatnonzero(np.linalg.norm(points - centre, axis=1) <= config.circle.circle_search * radius)
    if len(near) < config.circle.circle_min_points:
        raise MeshError(
            f"circle: only {len(near)} points near the template's disk; expected at least {config.circle.circle_min_points}"
        )
    rng = np.random.default_rng(0)
    pick = points[near]
    votes = pick
    if len(pick) > config.circle.circle_sample:
        votes = pick[rng.choice(len(pick), config.circle.circle_sample, replace=False)]
    triples = rng.integers(0, len(votes), (config.circle.circle_trials, 3))
    centres, radii = _circles_through(votes[triples[:, 0]], votes[triples[:, 1]], votes[triples[:, 2]])
    valid = (radii >= config.circle.circle_min_scale * radius) & (radii <= config.circle.circle_max_scale * radius)
    if not valid.any():
        raise MeshError(f"circle: no circle of about the template's radius {radius:.3f} m through the points")
    centres, radii = centres[valid], radii[valid]
    distance = np.hypot(votes[None, :, 0] - centres[:, None, 0], votes[None, :, 1] - centres[:, None, 1])
    support = (np.abs(distance - radii[:, None]) <= config.circle.circle_band).sum(axis=1)
    best = int(np.argmax(support))
    estimate = np.array([*centres[best], radii[best]])

    def residual(p, xy):
        return np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1]) - p[2]

    for _ in range(2):  # refine on the points of the circle, then once more on the refined set
        on = np.abs(residual(estimate, pick)) <= config.circle.circle_band
        if on.sum() < config.circle.circle_min_points:
            raise MeshError(f"circle: only {int(on.sum())} points lie on the fitted circle")
        estimate = least_squares(residual, estimate, args=(pick[on],)).x
    t, h, r = estimate
    r = abs(float(r))
    if not config.circle.circle_min_scale * radius <= r <= config.circle.circle_max_scale * radius:
        raise MeshError(f"circle: fitted radius {r:.3f} m is far from the template's {radius:.3f} m")
    inliers = np.zeros(len(points), dtype=bool)
    inliers[near[np.abs(residual(estimate, pick)) <= config.circle.circle_band]] = True
    rms = float(np.sqrt(np.mean(residual(estimate, points[inliers]) ** 2)))
    return CircleFit(np.array([t, h]), r, inliers, rms)


def circle_profile(centre: np.ndarray, radius: float, vertices: int) -> Profile:
    """A regular polygon of ``vertices`` corners with the circle's area (its corners lie
    slightly outside the circle, its edges slightly inside), counter-clockwise."""
    if vertices < 3 or radius <= 0:
        raise MeshError(f"circle: needs >= 3 vertices and a radius > 0, got {vertices} and {radius}")
    angle = 2 * np.pi * np.arange(vertices) / vertices
    scale = radius * np.sqrt(2 * np.pi / (vertices * np.sin(2 * np.pi / vertices)))
    outer = np.column_stack([centre[0] + scale * np.cos(angle), centre[1] + scale * np.sin(angle)])
    return Profile(outer)
