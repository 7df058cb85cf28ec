"""Rails (or a beam) on posts: an element along the axis made of a continuous part and
posts standing apart at intervals (classes the ontology marks ``bt:posted``: railings,
guardrails).

Swept as one section, such an element becomes a wall as high as its posts (a railing of
two 0.1 m rails on 1.1 m posts came out at three times its volume). Here its points are
split by how continuously each (t, h) cell of its section is seen along the axis: the
cells seen over most of the length are the rails, swept along it; the other points,
grouped along the axis, are the posts when those groups repeat at a regular spacing. All
posts of an element are alike, so their size comes from all their points together (each
post is seen from a few sides only), and a box of that size is placed at each of them.
The mesh is the union of the rails and the posts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile, sweep_mesh, sweep_stations


@dataclass(frozen=True, eq=False)
class PostSplit:
    """An element's points split into its continuous part and its posts.

    rails : (N,) bool, the points of the continuous part (rails, a beam)
    centres : (K,) float64, station of each post's middle, metres
    length : a post's extent along the axis, metres
    section : (t0, t1, h0, h1) of a post in the axis frame, metres
    """

    rails: np.ndarray
    centres: np.ndarray
    length: float
    section: tuple[float, float, float, float]


def continuous_cells(sth: np.ndarray, config: MeshConfig) -> np.ndarray:
    """(N,) bool: the points whose (t, h) cell is seen along most of the element.

    sth : (N, 3) float64 station, offset, height, metres. A cell's persistence is the
    share of the ``posts_station_bin`` long stretches of the element in which it holds a
    point; a cell is continuous at ``posts_continuous`` times the highest persistence (a
    sparse scan sees a rail in fewer stretches, and a post in fewer still)."""
    cell = config.sweep.posts_cell
    bins = np.floor((sth[:, 0] - sth[:, 0].min()) / config.sweep.posts_station_bin).astype(np.int64)
    count = int(bins.max()) + 1
    key = np.floor(sth[:, 1:] / cell).astype(np.int64)
    key -= key.min(axis=0)
    flat = key[:, 0] * (int(key[:, 1].max()) + 1) + key[:, 1]
    cells, inverse = np.unique(flat, return_inverse=True)
    seen = np.unique(inverse * count + bins)
    persistence = np.bincount(seen // count, minlength=len(cells)) / count
    continuous = persistence >= config.sweep.posts_continuous * persistence.max()
    return continuous[inverse]


def _near(sth: np.ndarray, mask: np.ndarray, config: MeshConfig) -> np.ndarray:
    """(N,) bool: points within one cell (in t and h) of a point of ``mask``."""
    from scipy.spatial import cKDTree

    if not mask.any():
        return np.zeros(len(sth), dtype=bool)
    distance, _ = cKDTree(sth[mask, 1:]).query(sth[:, 1:], distance_upper_bound=config.sweep.posts_cell)
    return np.isfinite(distance)


def _groups(stations: np.ndarray, gap: float) -> list[np.ndarray]:
    """Indices of ``stations`` split where consecutive sorted values lie ``gap`` apart."""
    order = np.argsort(stations)
    cuts = np.flatnonzero(np.diff(stations[order]) > gap) + 1
    return np.split(order, cuts)


def _regular(centres: np.ndarray, config: MeshConfig) -> bool:
    """True when ``centres`` (sorted) repeat at one spacing, a post left unseen now and then."""
    if len(centres) < config.sweep.posts_min_count:
        return False
    steps = np.diff(centres)
    spacing = float(np.median(steps))
    if spacing <= 0:
        return False
    multiple = steps / spacing
    off = np.abs(multiple - np.round(multiple))
    return bool(np.mean((off <= config.sweep.posts_regularity) & (np.round(multiple) >= 1)) >= 0.8)


def _faces(values: np.ndarray, band: float) -> tuple[float, float]:
    """The two faces bounding ``values`` (N,) (a coordinate of points on them), metres:
    the median of the values within ``band`` of the 1 % and 99 % quantiles, so scanner
    noise spreads them about the faces, not beyond."""
    low, high = np.quantile(values, [0.01, 0.99])
    return (float(np.median(values[values <= low + band])), float(np.median(values[values >= high - band])))


def split_posts(sth: np.ndarray, config: MeshConfig) -> PostSplit | None:
    """The rails and posts of a posted element's points ``sth`` (N, 3), or None when its
    points show no regularly repeating posts (a kerb-and-wall guardrail: swept whole)."""
    if len(sth) < config.sweep.posts_min_points * config.sweep.posts_min_count:
        return None
    rails = continuous_cells(sth, config)
    other = ~_near(sth, rails, config)
    if other.sum() < config.sweep.posts_min_points * config.sweep.posts_min_count or rails.sum() < config.sweep.posts_min_points:
        return None
    index = np.flatnonzero(other)
    groups = [index[g] for g in _groups(sth[index, 0], config.sweep.posts_gap)]
    groups = [g for g in groups if len(g) >= config.sweep.posts_min_points
              and np.ptp(sth[g, 0]) <= config.sweep.posts_max_length]
    if not groups:
        return None
    ranges = np.array([[sth[g, 0].min(), sth[g, 0].max()] for g in groups])
    centres = ranges.mean(axis=1)
    if not _regular(np.sort(centres), config):
        return None
    # posts repeat along the whole element: a few stray groups on a wall are no posts
    if len(centres) * float(np.median(np.diff(np.sort(centres)))) < 0.5 * np.ptp(sth[:, 0]):
        return None
    # every post is alike: its size is the median of the posts' own extents, so points of
    # a neighbouring element lent to some posts by labeling do not widen them all
    t0, t1 = (float(np.median([np.quantile(sth[g, 1], q) for g in groups])) for q in (0.05, 0.95))
    h0 = float(np.median([np.quantile(sth[g, 2], 0.02) for g in groups]))
    # a post seen from its side shows its length; one seen end-on shows none
    length = float(max(np.quantile([np.subtract(*np.quantile(sth[g, 0], [0.98, 0.02])) for g in groups], 0.75),
                       config.sweep.posts_cell))
    within = np.zeros(len(sth), dtype=bool)
    for a, b in ranges:
        within |= (sth[:, 0] >= a) & (sth[:, 0] <= b)
    h1 = float(np.quantile(sth[within, 2], 0.995))  # the post's top: the top rail it carries, or above
    if not (t1 > t0 and h1 > h0):
        return None
    return PostSplit(rails, np.sort(centres), length, (float(t0), float(t1), h0, h1))


def _hull_profile(th: np.ndarray, band: float) -> tuple[Profile, float] | None:
    """The convex hull of the points ``th`` (N, 2), moved inward onto its faces: by the
    median distance to it of the points within ``band`` of it (the hull runs through the
    outermost noisy points, the faces through their middle). Returns the profile and
    that distance, metres."""
    import shapely
    from shapely.geometry.polygon import orient

    hull = shapely.MultiPoint(th).convex_hull
    if hull.geom_type != "Polygon" or hull.area <= 0:
        return None
    distance = shapely.distance(hull.exterior, shapely.points(th))
    near = distance[distance <= band]
    inward = float(np.median(near)) if len(near) else 0.0
    if hull.area < 0.7 * hull.envelope.area:
        # a rail seen on two adjacent faces only: their hull is a triangle of half its
        # section (a round tube fills 79 % of its box, a seen square all of it)
        t0, t1 = _faces(th[:, 0], band)
        h0, h1 = _faces(th[:, 1], band)
        if t1 > t0 and h1 > h0:
            return Profile(np.array([[t0, h0], [t1, h0], [t1, h1], [t0, h1]])), inward
    inner = hull.buffer(-inward, join_style="mitre")
    if inner.is_empty or inner.geom_type != "Polygon":
        inner, inward = hull, 0.0
    return Profile(np.asarray(orient(inner, sign=1.0).exterior.coords)[:-1]), inward


def _rail_profiles(sth: np.ndarray, config: MeshConfig) -> tuple[list[Profile], float]:
    """One profile per rail, the rails being the connected parts of the points' (t, h)
    cells: the convex hull of each one's points, moved inward onto its faces. A rail is a
    few point spacings across, too few for an occupancy image of its section (its closing
    alone grew a 0.1 m rail by half its area). Returns the profiles and the median
    inward move (the points' spread about their faces), metres."""
    from scipy import ndimage

    cell = config.sweep.posts_cell
    key = np.floor(sth[:, 1:] / cell).astype(np.int64)
    key -= key.min(axis=0)
    grid = np.zeros(key.max(axis=0) + 1, dtype=bool)
    grid[key[:, 0], key[:, 1]] = True
    parts, count = ndimage.label(grid, structure=np.ones((3, 3)))
    part = parts[key[:, 0], key[:, 1]]
    profiles, moves = [], []
    for k in range(1, count + 1):
        own = part == k
        if own.sum() >= config.sweep.posts_min_points:
            made = _hull_profile(sth[own, 1:], cell / 2)
            if made is not None:
                profiles.append(made[0])
                moves.append(made[1])
    return profiles, float(np.median(moves)) if moves else 0.0


def rails_between(sth: np.ndarray, split: PostSplit, config: MeshConfig) -> np.ndarray:
    """(n, 3) the points of the continuous part between the posts (all of them when too
    few lie there): a cell straddling a rail's face also holds the points of the posts
    just beside it."""
    rails = sth[split.rails]
    reach = split.length / 2 + config.sweep.posts_cell
    between = np.abs(rails[:, 0, None] - split.centres[None, :]).min(axis=1) > reach
    return rails[between] if between.sum() >= config.sweep.posts_min_points else rails


def posted_mesh(sth: np.ndarray, axis: AxisFrame, split: PostSplit, config: MeshConfig,
                class_name: str, instance: int, drift=None) -> tuple[ElementMesh, dict]:
    """The union of the swept rails and a box per post; closed. Returns the mesh and its
    parameters (rails, posts, post size). drift : stations (S,) -> (S, 2) the (t, h) the
    element's points were moved back by along the axis (its wander off it), given back
    to the rails and posts; None = none."""
    import manifold3d

    from bridgetwin.mesh.geometry import manifold_to_arrays, to_manifold

    rails = rails_between(sth, split, config)
    profiles, _ = _rail_profiles(rails, config)
    if not profiles:
        raise MeshError(f"{class_name}_{instance}: no rail section in the points of its continuous part")
    lo, hi = float(sth[split.rails, 0].min()), float(sth[split.rails, 0].max())

    def swept(profile_list: list[Profile], stations: np.ndarray) -> ElementMesh:
        return sweep_mesh(profile_list, axis, stations, class_name, instance,
                          shifts=None if drift is None else drift(stations))

    solids = [swept(profiles, sweep_stations((lo, hi), config.sweep.sweep_station_step))]
    t0, t1, h0, h1 = split.section
    length = split.length
    box = Profile(np.array([[t0, h0], [t1, h0], [t1, h1], [t0, h1]]))
    for centre in split.centres:
        solids.append(swept([box], np.array([centre - length / 2, centre + length / 2])))
    origin = solids[0].vertices.mean(axis=0)
    parts = [to_manifold(ElementMesh(m.vertices - origin, m.faces, class_name, instance)) for m in solids]
    union = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    vertices, faces = manifold_to_arrays(union)
    params = {
        "profile": f"{len(profiles)} rail section(s) from the points seen along it, "
                   f"{len(split.centres)} posts of {t1 - t0:.3f} x {length:.3f} x {h1 - h0:.3f} m",
        "rails": len(profiles),
        "posts": len(split.centres),
        "post_size": [round(t1 - t0, 4), round(length, 4), round(h1 - h0, 4)],
        "profile_area": float(sum(p.area for p in profiles)),
        "voids": 0,
        "stations": [lo, hi],
    }
    return ElementMesh(vertices + origin, faces, class_name, instance), params
