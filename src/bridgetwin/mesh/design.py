"""Small elements (bearings) as their design solid.

A bearing is seen by a few dozen points on its side faces; a hull of them is a sliver.
Its design is known: the cross-section template's mask gives its width across the axis
and its height, the elevation template's mask (if there is one) its length along the
axis. The solid is that section carried along the axis over that length, centred on the
points (the middle of their 0.5-99.5 % range in station, offset and height), so the
axis orients it and the points place it. Masks are drawn grown for matching: of the
inward shifts ``template_shrinks`` the largest whose outline still spans the points'
range is taken. Any face but the hidden top and bottom spans a bearing's width or height
(a front face both), so the points bound the size from below and the design from above;
a distance fit would pull the outline onto the front face's points inside the section.
"""

from __future__ import annotations

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh, Template
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile, profiles_from_mask, sweep_mesh

#: quantiles of the points taken as their range (robust to a stray point)
_RANGE_QUANTILES = (0.005, 0.995)


def _centred_anchor(mask: np.ndarray, pixel_size: float, u: float, h: float) -> tuple[float, float]:
    """(u, h) of the top-left corner of ``mask`` that puts its pixels' bounding box
    centre at (u, h), metres."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        raise MeshError("design solid: the template's mask is empty")
    cu = 0.5 * (cols.min() + cols.max() + 1) * pixel_size
    ch = 0.5 * (rows.min() + rows.max() + 1) * pixel_size
    return u - cu, h + ch


def _spanning(mask: np.ndarray, pixel_size: float, anchor: tuple[float, float], span: np.ndarray,
              config: MeshConfig) -> tuple[list[Profile], float]:
    """The profiles of ``mask`` at the largest inward shift of ``config.template_shrinks``
    whose bounding box still spans ``span`` (2,) metres in (u, h), and that shift, pixels;
    the unshifted mask when even that is smaller than the span."""
    best = None
    for shrink in sorted(config.template_shrinks):
        profiles = profiles_from_mask(mask, pixel_size, anchor, config.profile_epsilon, shrink)
        if not profiles:
            break
        ring = np.concatenate([p.outer for p in profiles])
        if best is not None and np.any(np.ptp(ring, axis=0) < span):
            break
        best = (profiles, shrink)
    if best is None:
        raise MeshError("design solid: the template's mask gives no outline")
    return best


def design_solid(
    xyz: np.ndarray, class_name: str, instance: int, axis: AxisFrame, section: Template,
    elevation: Template | None, config: MeshConfig,
) -> tuple[ElementMesh, dict]:
    """The design solid of one small element and what it came from.

    xyz : (N, 3) float64 points of the instance, metres, project CRS (N >= 1)
    section : its cross-section template (mask = section in (t, h))
    elevation : its longitudinal template (mask = side view in (s, h)), or None: the
        length along the axis then is the points' station range
    Returns the closed mesh and its parameters (``solid`` = "design").
    """
    if len(xyz) == 0:
        raise MeshError(f"{class_name}_{instance}: no points to place the design solid")
    sth = axis.to_sth(np.asarray(xyz, dtype=np.float64))
    low, high = np.quantile(sth, _RANGE_QUANTILES, axis=0)
    # n points spread evenly over a face span (n - 1) / (n + 1) of it on average
    centre, span = 0.5 * (low + high), (high - low) * (len(sth) + 1) / max(len(sth) - 1, 1)
    anchor = _centred_anchor(section.mask, section.pixel_size, centre[1], centre[2])
    profiles, shrink = _spanning(section.mask, section.pixel_size, anchor, span[1:], config)
    along = "points' station range"
    s0, s1 = float(low[0]), float(high[0])
    if elevation is not None:
        s_anchor = _centred_anchor(elevation.mask, elevation.pixel_size, centre[0], centre[2])
        side, side_shrink = _spanning(elevation.mask, elevation.pixel_size, s_anchor, span[[0, 2]], config)
        s_values = np.concatenate([p.outer[:, 0] for p in side])
        s0, s1 = float(s_values.min()), float(s_values.max())
        along = f"elevation template {elevation.name} (outline moved {side_shrink} px inward)"
    if s1 - s0 < section.pixel_size:  # one face seen: its noise is no length
        raise MeshError(f"{class_name}_{instance}: the points span no length along the axis; "
                        "give an elevation template of the class")
    mesh = sweep_mesh(profiles, axis, np.array([s0, s1]), class_name, instance)
    params = {
        "solid": "design",
        "profile": f"template {section.name} (outline moved {shrink} px inward to span the points)",
        "along": along,
        "profile_area": float(sum(p.area for p in profiles)),
        "stations": [s0, s1],
        "centre_sth": [round(float(v), 4) for v in centre],
    }
    return mesh, params
