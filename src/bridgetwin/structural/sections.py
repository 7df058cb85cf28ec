"""Cross-sections cut from closed element meshes, and their properties (sectionproperties).

A cut is a plane through a mesh; its outline is polygonised with shapely into polygons with
holes in a 2D frame (u, v) of the plane. ``section_properties`` gives area, second moments
about the centroidal axes, torsion constant (warping analysis) and centroid.

Example::

    from shapely.geometry import box
    props = section_properties([(box(-0.5, -1, 0.5, 1), None)])
    props.area   # 2.0
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.errors import StructuralError

SIMPLIFY = 0.002  # metres: outlines are simplified this much before the section is meshed


@dataclass(frozen=True)
class SectionProperties:
    """Properties of a cross-section in its (u, v) frame; v is the member's local z.

    area : m2 (of the reference material when the section mixes materials)
    iy : second moment about the centroidal axis parallel to u (bending in the v direction), m4
    iz : second moment about the centroidal axis parallel to v, m4
    j : St Venant torsion constant, m4
    centroid : (u, v) of the (elastic) centroid, m
    width : extent along u, m
    depth : extent along v, m
    outline : exterior ring of the largest polygon, (K, 2) float, for the IFC profile
    holes : interior rings of that polygon, tuple of (K, 2) arrays
    """

    area: float
    iy: float
    iz: float
    j: float
    centroid: tuple[float, float]
    width: float
    depth: float
    outline: np.ndarray
    holes: tuple[np.ndarray, ...] = ()

    def as_dict(self) -> dict:
        return {
            "area": self.area, "iy": self.iy, "iz": self.iz, "j": self.j,
            "centroid": list(self.centroid), "width": self.width, "depth": self.depth,
        }


def cut_polygons(vertices: np.ndarray, faces: np.ndarray, origin: np.ndarray, normal: np.ndarray,
                 u_axis: np.ndarray, v_axis: np.ndarray, where: str):
    """The polygons (shapely, with holes) where the plane (``origin``, ``normal``) cuts a
    mesh, in coordinates u = (p - origin)·u_axis, v = (p - origin)·v_axis.

    vertices : (V, 3) float, faces : (F, 3) int
    where : names the element and the cut in messages, e.g. "box_girder_1 at station 12.0 m"
    Returns a shapely (Multi)Polygon, empty if the plane misses the mesh. Raises
    StructuralError when the cut outline is not closed (an open mesh).
    """
    import shapely
    import trimesh.intersections
    from shapely.ops import polygonize_full

    segments = trimesh.intersections.mesh_plane(
        _trimesh(vertices, faces), plane_normal=normal, plane_origin=origin
    )
    if len(segments) == 0:
        return shapely.Polygon()
    rel = segments - origin
    uv = np.stack([rel @ u_axis, rel @ v_axis], axis=-1).round(9)
    lines = shapely.multilinestrings(uv)
    noded = shapely.union_all(shapely.get_parts(lines))  # nodes the segments at shared ends
    polygons, cuts, dangles, invalid = polygonize_full(noded)
    faces_found = list(shapely.get_parts(polygons))
    if not faces_found or not dangles.is_empty or not invalid.is_empty:
        open_length = dangles.length + invalid.length
        raise StructuralError(
            f"{where}: the section cannot be computed, the cut outline is not closed "
            f"({open_length:.2f} m of open edges; the mesh is open); re-mesh the element watertight"
        )
    # faces of a planar arrangement: a hole is a face of its own; even-odd fill keeps the material
    rings = [shapely.Polygon(face.exterior) for face in faces_found]
    result = rings[0]
    for ring in rings[1:]:
        result = result.symmetric_difference(ring)
    return shapely.make_valid(result)


def _trimesh(vertices, faces):
    import trimesh

    return trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, int), process=False)


def section_properties(parts, mesh_elements: int = 300, where: str = "section", torsion: bool = True) -> SectionProperties:
    """Properties of a section made of ``parts``: (shapely polygon, (E, nu) or None).

    With several materials, area and second moments are those of the section transformed
    to the material of the largest part (E-weighted), as a beam element needs them.
    mesh_elements : target number of triangles of the finite element mesh of the warping
        analysis (torsion); area, centroid and second moments are exact on any triangulation
        and are computed on the coarsest one.
    torsion : False skips the warping analysis (j is then NaN), see :func:`with_torsion`.
    """
    import shapely

    pieces = []
    for polygon, stiffness in parts:
        for single in shapely.get_parts(polygon):
            if single.geom_type == "Polygon" and single.area > 1e-8:
                # a scanned outline has a vertex every few millimetres; 2 mm changes no property
                single = single.simplify(SIMPLIFY, preserve_topology=True)
                pieces.append((shapely.orient_polygons(single), stiffness))
    if not pieces:
        raise StructuralError(f"{where}: the section is empty; the plane misses the element")
    pieces = _disjoint(pieces)
    reference = max(pieces, key=lambda item: item[0].area)[1]
    e_ref = reference[0] if reference is not None else 1.0
    # each part on its own (the mesher is not given shared edges), combined E-weighted with
    # the parallel-axis theorem: exact for A, centroid and I; J summed (open parts)
    parts_done = []
    for polygon, stiffness in pieces:
        weight = stiffness[0] / e_ref if stiffness is not None and reference is not None else 1.0
        parts_done.append((weight, *_single(polygon, mesh_elements, torsion)))
    area = sum(w * a for w, a, *_ in parts_done)
    cx = sum(w * a * c[0] for w, a, c, *_ in parts_done) / area
    cy = sum(w * a * c[1] for w, a, c, *_ in parts_done) / area
    ixx = sum(w * (ix + a * (c[1] - cy) ** 2) for w, a, c, ix, iy, j in parts_done)
    iyy = sum(w * (iy + a * (c[0] - cx) ** 2) for w, a, c, ix, iy, j in parts_done)
    j = sum(w * jj for w, a, c, ix, iy, jj in parts_done) if torsion else float("nan")
    union = shapely.union_all([p for p, _ in pieces])
    minx, miny, maxx, maxy = union.bounds
    largest = max(shapely.get_parts(union), key=lambda p: p.area)
    return SectionProperties(
        area=float(area),
        iy=float(ixx),
        iz=float(iyy),
        j=float(j),
        centroid=(float(cx), float(cy)),
        width=float(maxx - minx),
        depth=float(maxy - miny),
        outline=np.asarray(largest.exterior.coords, dtype=float),
        holes=tuple(np.asarray(ring.coords, dtype=float) for ring in largest.interiors),
    )


GRID = 1e-4  # metres: parts are snapped to this grid and made disjoint before meshing


def _single(polygon, mesh_elements: int, torsion: bool):
    """(area, (cx, cy), ixx, iyy, j) of one polygon: geometric properties on its coarsest
    mesh (no area limit), the torsion constant from a warping analysis on a finer one, or
    Saint-Venant's estimate J = A^4 / (40 Ip) when that mesh fails."""
    from sectionproperties.analysis.section import Section
    from sectionproperties.pre.geometry import Geometry

    total = polygon.area
    geometry = Geometry(polygon)
    geometry.create_mesh(mesh_sizes=[total])
    section = Section(geometry)
    section.calculate_geometric_properties()
    area = section.get_area()
    ixx, iyy, _ = section.get_ic()
    centroid = section.get_c()
    j = float("nan")
    if torsion:
        try:
            geometry.create_mesh(mesh_sizes=[total / mesh_elements])
            fine = Section(geometry)
            fine.calculate_geometric_properties()
            fine.calculate_warping_properties()
            j = fine.get_j()
        except (ValueError, RuntimeError, KeyError):
            j = area**4 / (40.0 * (ixx + iyy))
    return float(area), (float(centroid[0]), float(centroid[1])), float(ixx), float(iyy), float(j)


def _disjoint(pieces):
    """Parts that touch or overlap by a sliver (a girder under a slab) are made disjoint,
    the larger keeping the shared area, on a common grid: the mesher fails on nearly
    coincident edges."""
    import shapely

    result, taken = [], None
    for polygon, stiffness in sorted(pieces, key=lambda item: -item[0].area):
        shape = shapely.set_precision(polygon, GRID)
        if taken is not None:
            shape = shapely.set_precision(shape.difference(taken), GRID)
        taken = shape if taken is None else shapely.set_precision(shapely.union(taken, shape), GRID)
        for single in shapely.get_parts(shape):
            if single.geom_type == "Polygon" and single.area > 1e-8:
                result.append((shapely.orient_polygons(single), stiffness))
    return result


def with_torsion(sections: list[SectionProperties], parts_of, mesh_elements: int = 300,
                 tolerance: float = 0.02) -> list[SectionProperties]:
    """``sections`` with their torsion constant: the warping analysis runs on one section
    of each group whose area and second moments agree within ``tolerance`` (relative); the
    others take its constant scaled by their polar moment (a prismatic deck is analysed once).

    parts_of : index -> the parts given to :func:`section_properties` for section ``index``
    """
    from dataclasses import replace

    done: list[tuple[SectionProperties, float]] = []
    result = []
    for index, section in enumerate(sections):
        match = None
        for reference, j in done:
            close = all(
                abs(a - b) <= tolerance * max(abs(b), 1e-12)
                for a, b in ((section.area, reference.area), (section.iy, reference.iy), (section.iz, reference.iz))
            )
            if close:
                match = (reference, j)
                break
        if match is None:
            full = section_properties(parts_of(index), mesh_elements, torsion=True)
            done.append((section, full.j))
            result.append(replace(section, j=full.j))
        else:
            reference, j = match
            scale = (section.iy + section.iz) / (reference.iy + reference.iz)
            result.append(replace(section, j=j * scale))
    return result
