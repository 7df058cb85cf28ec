"""How much of each element's surface a scan captured, against the synthetic ground truth.

A surface is sampled on a grid; a sample counts as seen when a point labelled with the
same element (class and instance) lies within ``radius_factor * spacing`` of it and within
``plane_tolerance`` of the sample's tangent plane (3 cm: three noise sigmas at 300 m), so
the unseen bottom of a thin pavement does not borrow the points of its top. The inside of a box girder and contact
faces are part of the surface, so a perfect scan of a hollow element stays below 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.synth.bridge import SynthBridge
from bridgetwin.synth.scan import face_normals, sample_surface


@dataclass(frozen=True)
class ClassCoverage:
    """Coverage of the instances of one class, shares in [0, 1].

    mean, min : over instances; area : the area-weighted share of the whole class surface;
    instances : how many instances the class has
    """

    mean: float
    min: float
    area: float
    instances: int


def surface_coverage(
    bridge: SynthBridge,
    cloud: PointCloud,
    spacing: float = 0.05,
    radius_factor: float = 2.0,
    sample_spacing: float = 0.25,
    seed: int = 0,
    neighbours: int = 8,
    plane_tolerance: float = 0.03,
) -> dict[tuple[str, int], float]:
    """Share of each element's surface seen by ``cloud``: {(class, instance): share}.

    bridge : the ground truth; cloud : a labelled scan of it (label and instance needed)
    spacing : the scan's point spacing, metres; a sample is seen if a point of its element
        lies within ``radius_factor * spacing``
    sample_spacing : grid step of the surface samples, metres (coarser is faster)
    neighbours : points examined per sample for the tangent-plane test
    plane_tolerance : largest distance of a seeing point from the sample's tangent plane
    """
    if not min(spacing, radius_factor, sample_spacing, plane_tolerance) > 0 or neighbours < 1:
        raise ParameterError(
            "surface_coverage: spacing, radius_factor, sample_spacing and plane_tolerance "
            "must be > 0 and neighbours >= 1"
        )
    if cloud.label is None or cloud.instance is None:
        raise ParameterError(
            f"{cloud.source}: surface_coverage needs class labels and instances; "
            "give a labelled cloud"
        )
    ids = {name: key for key, name in cloud.classes.items()}
    rng = np.random.default_rng(seed)
    local = cloud.xyz - cloud.origin
    radius = radius_factor * spacing
    coverage: dict[tuple[str, int], float] = {}
    for element in bridge.elements:
        vertices = element.vertices - cloud.origin
        samples, face = sample_surface(vertices, element.faces, sample_spacing, rng)
        if len(samples) == 0:
            continue
        key = ids.get(element.class_name)
        mine = (cloud.label == key) & (cloud.instance == element.instance) if key is not None else None
        if mine is None or not mine.any():
            coverage[(element.class_name, element.instance)] = 0.0
            continue
        points = local[mine]
        distance, index = cKDTree(points).query(samples, k=neighbours, distance_upper_bound=radius)
        found = np.isfinite(distance)
        index = np.where(found, index, 0)
        normal = face_normals(vertices, element.faces)[face]
        offset = np.einsum("nkj,nj->nk", points[index] - samples[:, None, :], normal)
        seen = (found & (np.abs(offset) <= plane_tolerance)).any(axis=1)
        coverage[(element.class_name, element.instance)] = float(seen.mean())
    return coverage


def class_coverage(bridge: SynthBridge, coverage: dict[tuple[str, int], float]) -> dict[str, ClassCoverage]:
    """Per class: mean and min of the instance shares and the area-weighted share."""
    areas = {}
    for element in bridge.elements:
        tri = element.vertices[element.faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        areas[(element.class_name, element.instance)] = 0.5 * float(
            np.sqrt(np.einsum("fj,fj->f", cross, cross)).sum()
        )
    result = {}
    for name in sorted({name for name, _ in coverage}):
        keys = [key for key in coverage if key[0] == name]
        shares = np.array([coverage[key] for key in keys])
        weights = np.array([areas.get(key, 0.0) for key in keys])
        area = float((shares * weights).sum() / weights.sum()) if weights.sum() > 0 else float(shares.mean())
        result[name] = ClassCoverage(float(shares.mean()), float(shares.min()), area, len(keys))
    return result
