"""Sweep across the bridge, for elements that are prisms across it (abutments).

An abutment is an L-shaped section in (distance along the bridge axis, height) -- the seat
in front, the back wall behind the girder end -- carried straight across the bridge over
the deck width. Its two side faces show the whole L to the scanners, its front faces and
top show the L's outline; its back face and its buried bottom are hardly seen. A partition
of such points into cells gives flat cells and loses volume; sweeping the section across
the bridge gives the solid with the faces no scanner saw.

The local frame is a straight, horizontal axis along the bridge axis's ``right`` vector at
the element's median station (not the element's own principal axes, which tilt when a large
part of the element is missing). In that frame (:mod:`bridgetwin.axis.frame`) the station
``s'`` runs across the bridge, the offset ``t'`` is minus the distance along the bridge
tangent and the height ``h'`` is the height above the bridge axis at that station, so the
section is the (t', h') projection of the points and the sweep runs over their s' extent.

The section comes from the points of the side faces (the ends of that extent), which show
it whole; points of neighbouring elements that labeling lent to the instance (the girder
end in front of the back wall, the pavement and guardrail above) lie elsewhere or above the
deck top and are left out. It is filled down below the ground line the scanner saw to the
lowest point, and its seen edges are fitted to the points (:mod:`bridgetwin.mesh.fit`).
When no side face shows the section (both parts missing), an abutment's section is the
region behind and below its front faces and top. An across element that stands on others
(a pier cap on its columns) is then cut to its outline seen along the bridge
(:func:`trimmed_across`): the filling down gives its tapering cantilevers a square foot.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import Alignment, ElementMesh
from bridgetwin.mesh.config import GROUND_CUT_CLASSES, STEPPED_CLASSES, MeshConfig
from bridgetwin.mesh.fit import fit_profiles_to_points
from bridgetwin.mesh.geometry import manifold_to_arrays, to_manifold
from bridgetwin.mesh.profile import (
    Profile,
    profiles_from_points,
    stepped_profiles_from_points,
    sweep_mesh,
)
from bridgetwin.mesh.robust import estimate_spacing


@dataclass(frozen=True, eq=False)
class AcrossFrame:
    """A straight, horizontal local axis across the bridge through one element.

    axis : the local axis frame; station s' from 0 to ``width`` along ``direction``
    station : bridge-axis station the frame is taken at (median of the points), metres
    origin : (3,) float64, metres, project CRS, the point s' = 0 (h' = 0 at its z)
    direction : (2,) float64, unit, the bridge axis's right vector at ``station`` in plan
    width : s' extent of the points, metres (the sweep runs from 0 to it)
    """

    axis: AxisFrame
    station: float
    origin: np.ndarray
    direction: np.ndarray
    width: float

    def describe(self) -> dict:
        """The frame as plain numbers, for a mesh's parameters."""
        return {
            "kind": "across",
            "station": round(self.station, 4),
            "origin": [round(float(v), 4) for v in self.origin],
            "direction": [round(float(v), 6) for v in self.direction],
            "width": round(self.width, 4),
        }


def plan_direction(xy: np.ndarray, right: np.ndarray, min_turn_deg: float) -> np.ndarray:
    """(2,) unit direction to sweep an across element along: the edge direction of the
    smallest rectangle around its plan points ``xy`` (N, 2) nearest to the bridge's
    ``right`` vector (2,), when it turns from it by at least ``min_turn_deg`` degrees (a
    skewed abutment runs along the skew, a flared wing wall is thin across its flare);
    else ``right``."""
    import shapely

    rectangle = shapely.MultiPoint(xy).minimum_rotated_rectangle
    if rectangle.geom_type != "Polygon":
        return right
    corners = np.asarray(rectangle.exterior.coords)[:3]
    edges = [e / np.hypot(*e) for e in (corners[1] - corners[0], corners[2] - corners[1]) if np.hypot(*e) > 0]
    if not edges:
        return right
    best = max((e if e @ right >= 0 else -e for e in edges), key=lambda e: float(e @ right))
    turn = np.degrees(np.arccos(np.clip(best @ right, -1.0, 1.0)))
    return best if min_turn_deg <= turn <= 45.0 else right


def across_frame(xyz: np.ndarray, axis: AxisFrame, sample: int = 20000, min_turn_deg: float | None = None) -> AcrossFrame:
    """The across-the-bridge frame of an element with points ``xyz`` (N, 3), metres, CRS.

    The frame's station is the median bridge-axis station of (a seeded sample of) the
    points; its direction the axis's right vector there, or, with ``min_turn_deg``, the
    element's own plan direction nearest to it (:func:`plan_direction`); its s' range the
    points' range along that direction. Raises :class:`MeshError` when the points span
    no width.
    """
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    pick = xyz if len(xyz) <= sample else xyz[np.random.default_rng(0).choice(len(xyz), sample, replace=False)]
    station = float(np.median(axis.to_sth(pick)[:, 0]))
    position = axis.position(np.array([station]))[0]
    direction = axis.right(np.array([station]))[0]
    if min_turn_deg is not None:
        direction = plan_direction(pick[:, :2], direction, min_turn_deg)
    u = (xyz[:, 0] - position[0]) * direction[0] + (xyz[:, 1] - position[1]) * direction[1]
    lo, hi = float(u.min()), float(u.max())
    if not hi - lo > 1e-6:
        raise MeshError(f"across sweep: the points span no width across the bridge (at station {station:.2f})")
    start = position[:2] + lo * direction
    end = position[:2] + hi * direction
    local = axis_frame(Alignment(np.array([[*start, position[2]], [*end, position[2]]])), step=hi - lo)
    return AcrossFrame(local, station, np.array([*start, position[2]]), direction, hi - lo)


def side_coverage(sth: np.ndarray, width: float, band: float, pixel: float) -> tuple[float, float]:
    """How much of the section each side face shows: the area, square metres, of the
    (t', h') pixels (``pixel`` metres) occupied by points within ``band`` metres of
    s' = 0 and of s' = ``width``.

    sth : (N, 3) float64, (s', t', h') metres in the :class:`AcrossFrame`.
    """

    def area(near: np.ndarray) -> float:
        if not near.any():
            return 0.0
        cells = np.floor(sth[near, 1:] / pixel).astype(np.int64)
        return float(len(np.unique(cells, axis=0))) * pixel * pixel

    return area(sth[:, 0] <= band), area(sth[:, 0] >= width - band)


def section_pixel(points: np.ndarray, config: MeshConfig) -> float:
    """Pixel of the section's occupancy image, metres: ``sweep_pixel``, or
    ``across_pixel_spacings`` point spacings of ``points`` (N, 3) when that is coarser, so
    the image's closing joins the points of a sparsely scanned face."""
    if len(points) < 2:
        return config.sweep.sweep_pixel
    try:
        spacing = estimate_spacing(points, config.clean.spacing_sample)
    except MeshError:  # all points coincide
        return config.sweep.sweep_pixel
    return max(config.sweep.sweep_pixel, config.across.across_pixel_spacings * spacing)


def _hull_area(th: np.ndarray) -> float:
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(th).volume)  # in 2D the "volume" is the area
    except QhullError:
        return 0.0


def across_profiles(
    sth: np.ndarray, frame: AcrossFrame, class_name: str, back: int, config: MeshConfig
) -> tuple[list[Profile] | None, str]:
    """The element's section in the :class:`AcrossFrame`, and where it came from.

    sth : (N, 3) float64, (s', t', h') metres of the element's points in ``frame``.
    back : +1 when the element's back (away from the span) lies at larger t', else -1.
    When a side face shows the section, the section is the (t', h') occupancy of the side
    faces' points (filled down to the lowest of all points, ``across_fill_down``);
    otherwise, for STEPPED_CLASSES, the region behind and below all points; otherwise None
    (the caller partitions the element). Seen outline edges are then fitted to all points.
    """
    hull = _hull_area(sth[:, 1:])
    band = config.across.across_side_band
    sides = side_coverage(sth, frame.width, band, config.across.across_side_pixel)
    # a few points (a fragment) may cover more pixels than their hull's area: at most all
    share = min(max(sides) / hull, 1.0) if hull > 0 else 0.0
    if share >= config.across.across_side_share:
        on_sides = sth[(sth[:, 0] <= band) | (sth[:, 0] >= frame.width - band)]
        pixel = section_pixel(on_sides, config)
        fill = config.across.across_fill_down
        bottom = float(sth[:, 2].min()) if fill else None
        profiles = profiles_from_points(
            on_sides, replace(config, sweep=replace(config.sweep, sweep_pixel=pixel)), fill_down=bottom,
            overhangs=class_name not in STEPPED_CLASSES, back=back if class_name in STEPPED_CLASSES else None,
        )
        source = f"points of the side faces: one shows {share:.0%} of the section ({pixel:.3f} m pixels)"
        if fill:
            source += ", filled down to the lowest point"
    elif class_name in STEPPED_CLASSES:
        pixel = section_pixel(sth, config)
        profiles = stepped_profiles_from_points(sth, replace(config, sweep=replace(config.sweep, sweep_pixel=pixel)), back)
        source = (
            f"points: no side face shows the section ({share:.0%}); the region behind and below "
            f"the points ({pixel:.3f} m pixels)"
        )
    else:
        return None, f"no side face shows the section ({share:.0%})"
    if config.fit.fit_profile and profiles:
        profiles, report = fit_profiles_to_points(profiles, sth[:, 1:], pixel, config)
        # the outline fitted is the points' raster outline, not a template's
        source += "; " + report.describe().replace("template outline", "raster outline")
    return profiles, source


def across_sweep(
    xyz: np.ndarray, class_name: str, instance: int, axis: AxisFrame, config: MeshConfig
) -> tuple[ElementMesh | None, dict]:
    """Sweep the section of an element that is a prism across the bridge over its width.

    xyz : (N, 3) float64, metres, project CRS, the instance's points (at least 4).
    Returns the closed mesh and its parameters (frame, profile source, extent across),
    or None and the reason when the section cannot be told (the caller partitions).
    """
    if len(xyz) > config.sweep.sweep_sample:
        xyz = xyz[np.random.default_rng(0).choice(len(xyz), config.sweep.sweep_sample, replace=False)]
    frame = across_frame(xyz, axis, min_turn_deg=config.across.across_min_turn_deg)
    under = frame.axis.to_sth(xyz)[:, 2] <= config.across.across_max_height
    if under.sum() < 4:
        raise MeshError(
            f"{class_name}_{instance}: fewer than 4 points lie under the deck top "
            f"(across_max_height {config.across.across_max_height} m above the axis); is the axis right?"
        )
    if not under.all():  # points of the guardrail or the pavement edge above it
        xyz = xyz[under]
        frame = across_frame(xyz, axis, min_turn_deg=config.across.across_min_turn_deg)
    sth = frame.axis.to_sth(xyz)
    # t' is minus the distance along the bridge tangent: the span lies at smaller t' for an
    # element in the first half of the axis, so its back is at larger t'
    back = 1 if frame.station < 0.5 * axis.length else -1
    profiles, source = across_profiles(sth, frame, class_name, back, config)
    params = {
        "frame": frame.describe(),
        "profile": source,
        "extent": [0.0, round(frame.width, 4)],
        "above_deck_dropped": int(len(under) - under.sum()),
    }
    if profiles is None:
        return None, params
    mesh = sweep_mesh(profiles, frame.axis, np.array([0.0, frame.width]), class_name, instance)
    params["profile_area"] = float(sum(p.area for p in profiles))
    if class_name not in GROUND_CUT_CLASSES:
        mesh, params["trimmed"] = trimmed_across(mesh, xyz, frame, class_name, instance, config)
    return mesh, params


def _along_frame(xyz: np.ndarray, frame: AcrossFrame) -> AxisFrame:
    """A straight, horizontal local axis through the element along the bridge (square to
    ``frame``'s direction, at its height), over the points' extent that way."""
    along = np.array([-frame.direction[1], frame.direction[0]])
    centre = frame.origin[:2] + 0.5 * frame.width * frame.direction
    u = (xyz[:, :2] - centre) @ along
    lo, hi = float(u.min()), float(u.max())
    ends = np.array([[*(centre + lo * along), frame.origin[2]], [*(centre + hi * along), frame.origin[2]]])
    return axis_frame(Alignment(ends), step=max(hi - lo, 1e-3))


def trimmed_across(mesh: ElementMesh, xyz: np.ndarray, frame: AcrossFrame, class_name: str, instance: int,
                   config: MeshConfig) -> tuple[ElementMesh, str]:
    """``mesh`` cut to the element's outline seen along the bridge, for an across element
    that stands on others (a pier cap): its side faces show the section along the bridge
    only down to where columns and girders hide it, so that section is filled down to
    the lowest point, while its front and back faces show the outline across the bridge
    (a cap's cantilevers tapering to their tips). The solid is the intersection of the two
    sweeps. Returns the mesh and what was done (the mesh unchanged when the outline across
    cannot be told or the intersection is empty)."""
    import manifold3d

    along = _along_frame(xyz, frame)
    sth = along.to_sth(xyz)
    pixel = section_pixel(sth, config)
    outline = profiles_from_points(sth, replace(config, sweep=replace(config.sweep, sweep_pixel=pixel)))
    if not outline:
        return mesh, "no outline across the bridge"
    across = sweep_mesh(outline, along, np.array([0.0, along.length]), class_name, instance)
    centre = mesh.vertices.mean(axis=0)
    shifted = [replace(m, vertices=m.vertices - centre) for m in (mesh, across)]
    solid = manifold3d.Manifold.batch_boolean([to_manifold(m) for m in shifted], manifold3d.OpType.Intersect)
    if solid.is_empty():
        return mesh, "the outline across the bridge misses the section along it"
    vertices, faces = manifold_to_arrays(solid)
    return ElementMesh(vertices + centre, faces, class_name, instance), f"to its outline across the bridge ({pixel:.3f} m pixels)"
