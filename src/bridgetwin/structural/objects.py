"""The analytical model derived from the physical one (element meshes + ontology).

What an element becomes is decided by its class's ``bt:structuralRole`` in the ontology:

- ``deck``: curve members along the axis, one per segment between nodes (support lines and
  ``segments_per_span`` points per span); each segment's section is cut from the meshes of
  every deck element at its middle station (sectionproperties), so the section varies
  where the meshes vary; the member line follows the sections' centroids;
- ``column``: curve members on the centreline, sections cut horizontally;
- ``cap``: a pier cap or head, a rigid body on the columns under it;
- ``bearing``: a point connection at its top, with the boundary condition of its type
  (fixed, guided, free: one fixed support line nearest to the middle of the bridge, one
  transversely restrained bearing per line) and the stiffness of its class; it stands on
  the column or support under it;
- ``support``: the ground under the bearings that stand on it;
- ``load``: superimposed dead load spread on the deck over its station range.

Coordinates are those of the IFC file (local engineering coordinates, metres, z up); the
axis frame (station s, offset t, height h) comes from the given alignment, or is fitted to
the deck.

Example::

    from bridgetwin.structural.objects import derive_from_ifc
    model = derive_from_ifc(ifcopenshell.open("bridge.ifc"))
    len(model.members), len(model.connections)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bridgetwin.core.errors import StructuralError
from bridgetwin.core.types import Alignment
from bridgetwin.model.alignment import quiet_kernel
from bridgetwin.model.ontology import ElementClass, Ontology, StructuralMaterial
from bridgetwin.structural.config import GRAVITY, StructuralOptions
from bridgetwin.structural.sections import SectionProperties, cut_polygons, section_properties, with_torsion


@dataclass(frozen=True, eq=False)
class PhysicalElement:
    """One element of the physical model.

    name : element tag, e.g. "pier_1" (names it in messages)
    spec : its ontology class
    vertices : (V, 3) float64, metres, model coordinates; faces : (F, 3) int64
    accommodated : bearings: (along, across) displacement accommodated, from the model's
        Pset_BearingCommon.DisplacementAccommodated [x, y, z] (x along the axis), or None
        to let the layout rule decide
    rests_on : a contact pad (no bearings in the model): the element it is the top of
    """

    name: str
    spec: ElementClass
    vertices: np.ndarray
    faces: np.ndarray
    accommodated: tuple[bool, bool] | None = None
    rests_on: str | None = None

    @property
    def volume(self) -> float:
        import trimesh

        return float(abs(trimesh.Trimesh(self.vertices, self.faces, process=False).volume))


@dataclass(frozen=True)
class Node:
    """A point of the analytical model: name, (x, y, z) in metres, the element it belongs to."""

    name: str
    xyz: tuple[float, float, float]
    element: str


@dataclass(frozen=True)
class Member:
    """A straight curve member between two nodes.

    kind : "deck", "column", "link" (rigid) or "bearing"
    start, end : node indices
    section : index into AnalyticalModel.sections
    material : material name (AnalyticalModel.materials)
    z_axis : (3,) unit vector, the member's local z (the section's v direction)
    stations : (s start, s end) along the axis for deck members, else None
    """

    name: str
    element: str
    kind: str
    start: int
    end: int
    section: int
    material: str
    z_axis: tuple[float, float, float]
    stations: tuple[float, float] | None = None


@dataclass(frozen=True)
class Support:
    """A restrained node: restraints (Dx, Dy, Dz, Rx, Ry, Rz) True = fixed; element = what
    gives the support (an abutment, a pier foundation)."""

    node: int
    element: str
    restraints: tuple[bool, bool, bool, bool, bool, bool]


@dataclass(frozen=True)
class Bearing:
    """A bearing: its member (bottom -> top node), its type and stiffness.

    condition : "fixed" (both horizontal directions restrained), "guided" (one), "free"
    longitudinal, transverse : whether each horizontal direction is restrained
    vertical_stiffness, longitudinal_stiffness, transverse_stiffness : N/m
    tangent : (3,) unit vector along the axis at the bearing
    stands_on : element under it
    """

    element: str
    member: int
    condition: str
    longitudinal: bool
    transverse: bool
    vertical_stiffness: float
    longitudinal_stiffness: float
    transverse_stiffness: float
    tangent: tuple[float, float, float]
    stands_on: str


@dataclass(frozen=True)
class LineLoad:
    """A uniform vertical load on a member: ``value`` N/m downward; case and element."""

    member: int
    value: float
    case: str
    element: str


@dataclass(frozen=True)
class PointLoad:
    """A vertical point load on a node: ``value`` N downward; case and element."""

    node: int
    value: float
    case: str
    element: str


@dataclass(frozen=True, eq=False)
class AnalyticalModel:
    """The analytical model of a bridge.

    nodes, members, sections, supports, bearings : see the classes above
    materials : name -> StructuralMaterial
    line_loads, point_loads : permanent loads, cases "self-weight" and "superimposed"
    deck_members : member indices of the deck, ordered by station
    support_stations : (K,) stations of the support lines, metres
    span_lengths : (K-1,) distances between support lines, metres
    carriageway : width the traffic loads are spread over, metres
    alignment : the axis used, model coordinates
    source : what the model was derived from, for messages
    """

    nodes: tuple[Node, ...]
    members: tuple[Member, ...]
    sections: tuple[SectionProperties, ...]
    materials: dict[str, StructuralMaterial]
    supports: tuple[Support, ...]
    bearings: tuple[Bearing, ...]
    line_loads: tuple[LineLoad, ...]
    point_loads: tuple[PointLoad, ...]
    deck_members: tuple[int, ...]
    support_stations: np.ndarray
    carriageway: float
    alignment: Alignment
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def span_lengths(self) -> np.ndarray:
        return np.diff(self.support_stations)

    @property
    def connections(self) -> tuple[int, ...]:
        """Nodes written as IfcStructuralPointConnection: every node."""
        return tuple(range(len(self.nodes)))

    def total_load(self, case: str) -> float:
        """Sum of the permanent loads of ``case``, N (downward)."""
        total = sum(p.value for p in self.point_loads if p.case == case)
        for load in self.line_loads:
            if load.case == case:
                total += load.value * self.length(load.member)
        return float(total)

    def length(self, member: int) -> float:
        m = self.members[member]
        return float(np.linalg.norm(np.subtract(self.nodes[m.end].xyz, self.nodes[m.start].xyz)))


# --- derivation ---------------------------------------------------------------------------


def derive_model(
    elements: list[PhysicalElement],
    ontology: Ontology,
    alignment: Alignment | None = None,
    options: StructuralOptions | None = None,
    source: str = "model",
) -> AnalyticalModel:
    """The analytical model of ``elements``; ``alignment`` in model coordinates, or None to
    fit the axis to the deck. Raises StructuralError naming the element at fault.

    >>> model = derive_model(elements_from_meshes(meshes, ontology), ontology, alignment)  # doctest: +SKIP
    >>> len(model.members), len(model.bearings)  # doctest: +SKIP
    (31, 8)
    """
    from bridgetwin.axis.frame import axis_frame

    options = options or StructuralOptions()
    by_role: dict[str, list[PhysicalElement]] = {}
    for element in elements:
        if element.spec.structural_role is not None:
            by_role.setdefault(element.spec.structural_role, []).append(element)
    deck = by_role.get("deck", [])
    if not deck:
        raise StructuralError(
            f"{source}: no axis to put members on: no element has bt:structuralRole 'deck' in "
            f"{ontology.source} (deck, girders, box girder); add one, or check the element classes"
        )
    alignment = alignment if alignment is not None else fit_axis(deck)
    frame = axis_frame(alignment, step=0.5)
    bases = by_role.get("column", []) + by_role.get("cap", []) + by_role.get("support", [])
    notes: list[str] = []
    if not by_role.get("bearing"):
        # an integral or slab bridge: the deck rests on its piers and abutments directly
        by_role["bearing"] = _direct_contacts(deck, bases, frame, options.mesh.bearing_search)
        if not by_role["bearing"]:
            raise StructuralError(
                f"{source}: the model has no bearings (no element with bt:structuralRole 'bearing') and "
                "no column, cap or support touches the deck; the deck has nothing to stand on; add the bearings"
            )
        names = sorted({e.name.split(":")[0] for e in by_role["bearing"]})
        notes.append(f"no bearings: the deck rests directly (rigid contacts) on {', '.join(names)}")
        elements = elements + by_role["bearing"]
    materials = _materials(elements, ontology)
    builder = _Builder(frame, materials, options, source)
    builder.notes.extend(notes)
    standing = _standing(by_role["bearing"], bases, options, builder.notes)
    builder.deck(deck, [bearing for bearing, _ in standing])
    builder.columns(by_role.get("column", []))
    builder.caps(by_role.get("cap", []), by_role.get("column", []))
    builder.bearings(standing)
    builder.superimposed(by_role.get("load", []))
    builder.carriageway = _carriageway(elements, frame, builder)
    return builder.model(alignment)


def _materials(elements: list[PhysicalElement], ontology: Ontology) -> dict[str, StructuralMaterial]:
    """The structural material of every element that takes part; StructuralError naming
    the element and the material when a value the analysis needs is missing."""
    found: dict[str, StructuralMaterial] = {}
    for element in elements:
        role = element.spec.structural_role
        if role is None or role == "support":
            continue
        name = element.spec.material
        material = ontology.material(name) if name else None
        if material is None:
            raise StructuralError(
                f"{element.name}: its material '{name}' is not a bt:StructuralMaterial in {ontology.source}; "
                "add one with bt:name, bt:youngsModulus, bt:shearModulus and bt:massDensity"
            )
        if material.mass_density is None:
            raise StructuralError(
                f"{element.name}: material '{name}' has no bt:massDensity in {ontology.source}; add it (kg/m3)"
            )
        if role in ("deck", "column") and (not material.youngs_modulus or not material.shear_modulus):
            raise StructuralError(
                f"{element.name}: material '{name}' has no stiffness (bt:youngsModulus and bt:shearModulus, Pa) "
                f"in {ontology.source}; add them to the material"
            )
        if role == "bearing" and not element.spec.vertical_stiffness:
            raise StructuralError(
                f"{element.name}: class '{element.spec.key}' has no bt:verticalStiffness (N/m) in {ontology.source}; add it"
            )
        found[name] = material
    return found


def fit_axis(deck: list[PhysicalElement], step: float = 2.0) -> Alignment:
    """An axis through the deck: the middle of its plan extent and its top, every ``step``
    metres along its principal direction (straight or gently curved decks).

    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.model.ontology import load_ontology
    >>> box = trimesh.creation.box((40.0, 6.0, 2.0))
    >>> vertices, faces = trimesh.remesh.subdivide_to_size(box.vertices, box.faces, max_edge=1.0)
    >>> deck = elements_from_meshes([ElementMesh(vertices, faces, "box_girder", 1)], load_ontology())
    >>> axis = fit_axis(deck, step=10.0)
    >>> sorted({round(abs(x), 1) for x in axis.points[[0, -1], 0].tolist()}), sorted({round(z, 1) for z in axis.points[:, 2].tolist()})
    ([20.0], [1.0])
    """
    points = np.concatenate([e.vertices for e in deck])
    centre = points[:, :2].mean(axis=0)
    _, _, vt = np.linalg.svd(points[:, :2] - centre, full_matrices=False)
    along, across = vt[0], np.array([-vt[0][1], vt[0][0]])
    a = (points[:, :2] - centre) @ along
    c = (points[:, :2] - centre) @ across
    edges = np.arange(a.min(), a.max() + step, step)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (a >= lo) & (a <= hi)
        if inside.sum() < 3:
            continue
        mid_c = 0.5 * (c[inside].min() + c[inside].max())
        xy = centre + 0.5 * (lo + hi) * along + mid_c * across
        rows.append([xy[0], xy[1], points[inside, 2].max()])
    rows = np.asarray(rows)
    if len(rows) < 2:
        raise StructuralError(f"{deck[0].name}: the deck is too short to fit an axis to; give the axis file")
    ends = []
    for k, value in ((0, a.min()), (-1, a.max())):
        xy = centre + value * along + (rows[k, :2] - centre) @ across * across
        ends.append([xy[0], xy[1], rows[k, 2]])
    return Alignment(np.vstack([ends[0], rows, ends[1]]))


class _Builder:
    """Accumulates nodes, members and loads; one method per role."""

    def __init__(self, frame, materials, options: StructuralOptions, source: str) -> None:
        self.frame = frame
        self.materials = materials
        self.options = options
        self.source = source
        self.nodes: list[Node] = []
        self.members: list[Member] = []
        self.sections: list[SectionProperties] = []
        self.supports: list[Support] = []
        self.bearing_list: list[Bearing] = []
        self.line_loads: list[LineLoad] = []
        self.point_loads: list[PointLoad] = []
        self.deck_members: list[int] = []
        self.column_tops: dict[str, int] = {}
        self.support_stations = np.zeros(0)
        self.carriageway = 0.0
        self.notes: list[str] = []
        self.deck_width = 0.0
        self._rigid: int | None = None
        self._rigid_material = ""

    def node(self, name: str, xyz, element: str) -> int:
        self.nodes.append(Node(name, tuple(float(v) for v in xyz), element))
        return len(self.nodes) - 1

    def member(self, **values) -> int:
        self.members.append(Member(**values))
        return len(self.members) - 1

    def section(self, props: SectionProperties) -> int:
        self.sections.append(props)
        return len(self.sections) - 1

    # --- deck -------------------------------------------------------------------------------

    def deck(self, deck: list[PhysicalElement], bearings: list[PhysicalElement]) -> None:
        frame, opt = self.frame, self.options.mesh
        ranges = {e.name: _station_range(frame, e.vertices) for e in deck}
        s_min = min(r[0] for r in ranges.values())
        s_max = max(r[1] for r in ranges.values())
        lines = _support_lines(frame, bearings, opt.support_line_tolerance)
        lines = np.clip(lines, s_min, s_max)
        self.support_stations = lines
        stations = [s_min]
        for a, b in zip(lines[:-1], lines[1:]):
            stations.extend(np.linspace(a, b, opt.segments_per_span + 1))
        stations.extend([lines[0], lines[-1], s_max])
        stations = np.unique(np.round(stations, 6))
        keep = np.concatenate([[True], np.diff(stations) > 0.05])
        stations = stations[keep]
        for value in lines:  # every support line is a node station
            stations[np.argmin(abs(stations - value))] = value
        self.deck_stations = stations
        mids = 0.5 * (stations[:-1] + stations[1:])
        props, part_areas, all_parts = [], [], []
        for s in mids:
            origin = frame.position(np.array([s]))[0]
            tangent = np.append(frame.tangent(np.array([s]))[0], 0.0)
            right = np.append(frame.right(np.array([s]))[0], 0.0)
            parts, areas = [], {}
            for element in deck:
                lo, hi = ranges[element.name]
                if not lo <= s <= hi:
                    continue
                where = f"{element.name} at station {s:.2f} m"
                polygon = cut_polygons(element.vertices, element.faces, origin, tangent, right, np.array([0, 0, 1.0]), where)
                if polygon.is_empty:
                    continue
                material = self.materials[element.spec.material]
                parts.append((polygon, (material.youngs_modulus, material.poisson_ratio or 0.2), element))
                areas[element.name] = polygon.area
            if not parts:
                raise StructuralError(
                    f"{self.source}: no deck element crosses station {s:.2f} m between the support lines; "
                    "the deck is interrupted or the axis does not follow it"
                )
            section = section_properties(
                [(p, stiff) for p, stiff, _ in parts], opt.section_mesh_elements,
                where=f"deck section at station {s:.2f} m", torsion=False,
            )
            main = max(parts, key=lambda item: item[0].area)[2]
            props.append((section, main))
            part_areas.append(areas)
            all_parts.append([(p, stiff) for p, stiff, _ in parts])
            self.deck_width = max(self.deck_width, section.width)
        torsion = with_torsion([p for p, _ in props], lambda k: all_parts[k], opt.section_mesh_elements)
        props = [(t, main) for t, (_, main) in zip(torsion, props)]
        centroids = np.array([p.centroid for p, _ in props])
        t_nodes = np.interp(stations, mids, centroids[:, 0])
        h_nodes = np.interp(stations, mids, centroids[:, 1])
        xyz = frame.from_sth(np.column_stack([stations, t_nodes, h_nodes]))
        node_ids = [self.node(f"deck@{s:.2f}", p, props[min(k, len(props) - 1)][1].name) for k, (s, p) in enumerate(zip(stations, xyz))]
        self.deck_stations_nodes = np.array(stations), np.array(node_ids)
        weights: dict[str, list[tuple[int, float]]] = {}
        for k, ((section, main), areas) in enumerate(zip(props, part_areas)):
            index = self.member(
                name=f"{main.name}/{k + 1}", element=main.name, kind="deck",
                start=node_ids[k], end=node_ids[k + 1], section=self.section(section),
                material=main.spec.material, z_axis=(0.0, 0.0, 1.0), stations=(float(stations[k]), float(stations[k + 1])),
            )
            self.deck_members.append(index)
            length = float(np.linalg.norm(xyz[k + 1] - xyz[k]))
            for name, area in areas.items():
                weights.setdefault(name, []).append((index, area * length))
        for element in deck:
            self._spread_weight(element, weights.get(element.name, []), "self-weight")

    def _spread_weight(self, element: PhysicalElement, shares: list[tuple[int, float]], case: str) -> None:
        """Volume x density x g of ``element`` spread on members in proportion to ``shares``
        (member, weight), as a uniform load on each member."""
        total = sum(w for _, w in shares)
        if total <= 0:
            self.notes.append(f"{element.name}: not over any member; its weight is left out")
            return
        weight = element.volume * self.materials[element.spec.material].mass_density * GRAVITY
        for member, share in shares:
            length = self._length(member)
            self.line_loads.append(LineLoad(member, weight * share / total / length, case, element.name))

    def _length(self, member: int) -> float:
        m = self.members[member]
        return float(np.linalg.norm(np.subtract(self.nodes[m.end].xyz, self.nodes[m.start].xyz)))

    # --- columns ------------------------------------------------------------------------------

    def columns(self, columns: list[PhysicalElement]) -> None:
        opt = self.options.mesh
        for element in columns:
            z0, z1 = float(element.vertices[:, 2].min()), float(element.vertices[:, 2].max())
            heights = np.linspace(z0, z1, opt.column_segments + 1)
            mids = 0.5 * (heights[:-1] + heights[1:])
            props, polygons = [], []
            for z in mids:
                where = f"{element.name} at height {z:.2f} m"
                polygon = cut_polygons(
                    element.vertices, element.faces, np.array([0, 0, z]), np.array([0, 0, 1.0]),
                    np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), where,
                )
                polygons.append([(polygon, None)])
                props.append(section_properties(polygons[-1], opt.section_mesh_elements, where=where, torsion=False))
            props = with_torsion(props, lambda k: polygons[k], opt.section_mesh_elements)
            centroids = np.array([p.centroid for p in props])
            cx = np.interp(heights, mids, centroids[:, 0])
            cy = np.interp(heights, mids, centroids[:, 1])
            ids = [self.node(f"{element.name}@z={z:.2f}", (x, y, z), element.name) for x, y, z in zip(cx, cy, heights)]
            self.supports.append(Support(ids[0], element.name, (True,) * 6))
            shares = []
            for k, section in enumerate(props):
                index = self.member(
                    name=f"{element.name}/{k + 1}", element=element.name, kind="column",
                    start=ids[k], end=ids[k + 1], section=self.section(section),
                    material=element.spec.material, z_axis=(0.0, 1.0, 0.0),
                )
                shares.append((index, section.area * self._length(index)))
            self._spread_weight(element, shares, "self-weight")
            self.column_tops[element.name] = ids[-1]

    # --- caps ---------------------------------------------------------------------------------

    def caps(self, caps: list[PhysicalElement], columns: list[PhysicalElement]) -> None:
        """A node at each cap's centre of mass, linked rigidly to the tops of the columns
        whose top is under it; its weight as a point load there."""
        import trimesh

        search = self.options.mesh.bearing_search
        for cap in caps:
            lo, hi = cap.vertices.min(axis=0), cap.vertices.max(axis=0)
            centre = trimesh.Trimesh(cap.vertices, cap.faces, process=False).center_mass
            if not np.all(np.isfinite(centre)):
                centre = 0.5 * (lo + hi)
            node = self.node(f"{cap.name}@centre", centre, cap.name)
            under = []
            for column in columns:
                top = np.asarray(self.nodes[self.column_tops[column.name]].xyz)
                inside = np.all(top[:2] >= lo[:2] - search) and np.all(top[:2] <= hi[:2] + search)
                if inside and lo[2] - search <= top[2] <= hi[2] + search:
                    under.append(column.name)
                    self._link(f"{column.name}->{cap.name}", cap.name, self.column_tops[column.name], node)
            if not under:
                raise StructuralError(
                    f"{cap.name}: the pier cap stands on no column (nothing with bt:structuralRole 'column' "
                    f"within {search} m under it); add the columns under it"
                )
            self.column_tops[cap.name] = node
            weight = cap.volume * self.materials[cap.spec.material].mass_density * GRAVITY
            self.point_loads.append(PointLoad(node, weight, "self-weight", cap.name))

    # --- bearings -----------------------------------------------------------------------------

    def bearings(self, standing: list[tuple[PhysicalElement, PhysicalElement]]) -> None:
        frame = self.frame
        records = []
        for element, base in standing:
            lo, hi = element.vertices.min(axis=0), element.vertices.max(axis=0)
            centre = 0.5 * (lo + hi)
            s, t, _ = frame.to_sth(centre[None, :])[0]
            records.append((element, lo, hi, centre, float(s), float(t), base))
        lines = self.support_stations
        line_of = [int(np.argmin(abs(lines - r[4]))) for r in records]
        fixed_line = self._fixed_line(records, line_of)
        stations, node_ids = self.deck_stations_nodes
        for (element, lo, hi, centre, s, t, base), line in zip(records, line_of):
            same_line = [r for r, l in zip(records, line_of) if l == line]
            guide = min(same_line, key=lambda r: (abs(r[5]), r[0].name))[0] is element
            longitudinal, transverse = line == fixed_line, guide
            if element.accommodated is not None:  # the model says what the bearing is
                longitudinal, transverse = (not free for free in element.accommodated)
            condition = "fixed" if longitudinal and transverse else "guided" if longitudinal or transverse else "free"
            spec = element.spec
            k_restrained = spec.restraint_stiffness if spec.restraint_stiffness is not None else spec.vertical_stiffness
            k_free = spec.sliding_stiffness if spec.sliding_stiffness is not None else 0.0
            bottom = self.node(f"{element.name}:bottom", (centre[0], centre[1], lo[2]), element.name)
            top = self.node(f"{element.name}:top", (centre[0], centre[1], hi[2]), element.name)
            tangent = np.append(frame.tangent(np.array([s]))[0], 0.0)
            right = np.append(frame.right(np.array([s]))[0], 0.0)
            height = max(float(hi[2] - lo[2]), 0.01)
            section = self.section(_bearing_section(
                spec.vertical_stiffness, k_restrained if longitudinal else k_free,
                k_restrained if transverse else k_free, height, self.materials[spec.material].youngs_modulus or 1e9,
            ))
            member = self.member(
                name=f"{element.name}", element=element.name, kind="bearing", start=bottom, end=top,
                section=section, material=spec.material, z_axis=tuple(float(v) for v in right),
            )
            self.bearing_list.append(Bearing(
                element.name, member, condition, longitudinal, transverse, float(spec.vertical_stiffness),
                float(k_restrained if longitudinal else k_free), float(k_restrained if transverse else k_free),
                tuple(float(v) for v in tangent), base.name,
            ))
            deck_node = int(node_ids[np.argmin(abs(stations - lines[line]))])
            self._link(f"{element.name}->deck", element.name, top, deck_node)
            if base.spec.structural_role in ("column", "cap"):
                self._link(f"{base.name}->{element.name}", element.name, self.column_tops[base.name], bottom)
            else:
                self.supports.append(Support(bottom, base.name, (True,) * 6))
            weight = element.volume * self.materials[spec.material].mass_density * GRAVITY
            self.point_loads.append(PointLoad(top, weight, "self-weight", element.name))

    def _fixed_line(self, records, line_of) -> int:
        """The support line with the longitudinally fixed bearings: the one standing on
        columns nearest to the middle of the bridge (else the middle-most line)."""
        lines = self.support_stations
        middle = 0.5 * (lines[0] + lines[-1])
        on_columns = {l for r, l in zip(records, line_of) if r[6].spec.structural_role in ("column", "cap")}
        candidates = sorted(on_columns) or list(range(len(lines)))
        return min(candidates, key=lambda l: (abs(lines[l] - middle), l))

    def _link(self, name: str, element: str, start: int, end: int) -> None:
        """A rigid member (``rigid_factor`` times the stiffest deck section); two nodes at
        the same place are tied by a short vertical link instead."""
        if np.linalg.norm(np.subtract(self.nodes[end].xyz, self.nodes[start].xyz)) < 1e-3:
            x, y, z = self.nodes[end].xyz
            self.nodes[end] = Node(self.nodes[end].name, (x, y, z + 0.01), self.nodes[end].element)
        if self._rigid is None:
            deck = [self.sections[self.members[m].section] for m in self.deck_members]
            factor = self.options.rigid_factor
            a = max(s.area for s in deck) * factor
            i = max(max(s.iy, s.iz) for s in deck) * factor
            self._rigid = self.section(SectionProperties(a, i, i, i, (0.0, 0.0), 0.0, 0.0, np.zeros((0, 2))))
            self._rigid_material = self.members[self.deck_members[0]].material
        start_xyz, end_xyz = np.array(self.nodes[start].xyz), np.array(self.nodes[end].xyz)
        direction = end_xyz - start_xyz
        z_axis = (0.0, 0.0, 1.0) if abs(direction[2]) < 0.9 * np.linalg.norm(direction) else (0.0, 1.0, 0.0)
        self.member(name=name, element=element, kind="link", start=start, end=end, section=self._rigid,
                    material=self._rigid_material, z_axis=z_axis)

    # --- superimposed dead load ---------------------------------------------------------------

    def superimposed(self, loads: list[PhysicalElement]) -> None:
        for element in loads:
            s0, s1 = _station_range(self.frame, element.vertices)
            shares = []
            for index in self.deck_members:
                a, b = self.members[index].stations
                overlap = max(0.0, min(b, s1) - max(a, s0))
                if overlap > 0:
                    shares.append((index, overlap / (b - a) * self._length(index)))
            self._spread_weight(element, shares, "superimposed")

    def model(self, alignment: Alignment) -> AnalyticalModel:
        return AnalyticalModel(
            nodes=tuple(self.nodes), members=tuple(self.members), sections=tuple(self.sections),
            materials=dict(self.materials), supports=tuple(self.supports), bearings=tuple(self.bearing_list),
            line_loads=tuple(self.line_loads), point_loads=tuple(self.point_loads),
            deck_members=tuple(self.deck_members), support_stations=np.asarray(self.support_stations),
            carriageway=float(self.carriageway), alignment=alignment, source=self.source, notes=tuple(self.notes),
        )


def _station_range(frame, vertices: np.ndarray) -> tuple[float, float]:
    s = frame.to_sth(vertices)[:, 0]
    return float(s.min()), float(s.max())


def _support_lines(frame, bearings: list[PhysicalElement], tolerance: float) -> np.ndarray:
    """(K,) stations of the support lines: bearings clustered by station."""
    centres = np.array([0.5 * (b.vertices.min(axis=0) + b.vertices.max(axis=0)) for b in bearings])
    s = np.sort(frame.to_sth(centres)[:, 0])
    groups = np.split(s, np.where(np.diff(s) > tolerance)[0] + 1)
    lines = np.array([g.mean() for g in groups])
    if len(lines) < 2:
        raise StructuralError(
            f"{bearings[0].name}: all bearings stand on one support line (station {lines[0]:.2f} m); "
            "the deck needs at least two support lines"
        )
    return lines


RIGID_CONTACT = 1.0e12  # N/m: a deck resting directly on a pier or seat


def _direct_contacts(deck: list[PhysicalElement], bases: list[PhysicalElement], frame, search: float) -> list[PhysicalElement]:
    """Contact pads where a column, cap or support touches the deck from below, as rigid,
    fixed bearings (small boxes under the soffit): one per base, or two at the sides when
    the contact is wider than 1 m across the axis (so the deck is held in torsion)."""
    import dataclasses

    import trimesh

    deck_mesh = trimesh.util.concatenate([trimesh.Trimesh(e.vertices, e.faces, process=False) for e in deck])
    pads = []
    for base in bases:
        surface = trimesh.Trimesh(base.vertices, base.faces, process=False)
        points = np.vstack([base.vertices, trimesh.sample.sample_surface(surface, 4000, seed=0)[0]])
        _, distance, _ = deck_mesh.nearest.on_surface(points)
        close = points[distance <= search]
        if len(close) == 0:
            continue
        top = float(close[:, 2].max())
        close = close[close[:, 2] >= top - search]
        t = frame.to_sth(close)[:, 1]
        groups = [close] if np.ptp(t) <= 1.0 else [close[t <= np.median(t)], close[t > np.median(t)]]
        spec = dataclasses.replace(
            base.spec, structural_role="bearing", vertical_stiffness=RIGID_CONTACT,
            restraint_stiffness=RIGID_CONTACT, sliding_stiffness=RIGID_CONTACT,
        )
        for k, group in enumerate(groups):
            centre = group.mean(axis=0)
            box = trimesh.creation.box([0.2, 0.2, 0.05])
            box.apply_translation([centre[0], centre[1], top - 0.025])
            pads.append(PhysicalElement(
                f"{base.name}:contact{k + 1}", spec, np.asarray(box.vertices), np.asarray(box.faces),
                (False, False), rests_on=base.name,
            ))
    return pads


def _standing(bearings: list[PhysicalElement], bases: list[PhysicalElement], options: StructuralOptions,
              notes: list[str]) -> list[tuple[PhysicalElement, PhysicalElement]]:
    """(bearing, what it stands on) for every bearing; a bearing that stands on nothing
    is left out with a note when ``options.mesh.skip_unsupported_bearings`` (a fragment of
    a reconstruction), else it stops the derivation. No bearing left is an error."""
    standing = []
    for bearing in bearings:
        lo, hi = bearing.vertices.min(axis=0), bearing.vertices.max(axis=0)
        if bearing.rests_on is not None:
            standing.append((bearing, next(b for b in bases if b.name == bearing.rests_on)))
            continue
        try:
            standing.append((bearing, _base_under(bearing, lo, hi, bases, options.mesh.bearing_search)))
        except StructuralError as error:
            if not options.mesh.skip_unsupported_bearings:
                raise
            notes.append(f"left out: {error}")
    if not standing:
        raise StructuralError(
            f"{bearings[0].name}: no bearing stands on a column or support; the deck has nothing to stand on"
        )
    return standing


def _base_under(element: PhysicalElement, lo, hi, bases: list[PhysicalElement], search: float) -> PhysicalElement:
    """The column or support right under the bearing: a ray cast down from above the
    bearing's bottom at its centre and corners hits it within ``search``, or it holds the
    bearing's foot."""
    import trimesh

    centre = 0.5 * (lo + hi)
    inset = 0.25 * (hi - lo)
    probes = np.array([
        [centre[0], centre[1]], [lo[0] + inset[0], lo[1] + inset[1]], [hi[0] - inset[0], hi[1] - inset[1]],
        [lo[0] + inset[0], hi[1] - inset[1]], [hi[0] - inset[0], lo[1] + inset[1]],
    ])
    origins = np.column_stack([probes, np.full(len(probes), lo[2] + search)])
    directions = np.tile([0.0, 0.0, -1.0], (len(probes), 1))
    best, gap = None, np.inf
    for base in bases:
        blo, bhi = base.vertices.min(axis=0), base.vertices.max(axis=0)
        if np.any(centre[:2] < blo[:2] - search) or np.any(centre[:2] > bhi[:2] + search):
            continue
        mesh = trimesh.Trimesh(base.vertices, base.faces, process=False)
        locations, _, _ = mesh.ray.intersects_location(origins, directions)
        distance = float(np.min(np.abs(locations[:, 2] - lo[2]))) if len(locations) else np.inf
        # a reconstructed base may enclose the bearing's foot (a seat meshed as a prism)
        foot = np.column_stack([probes, np.full(len(probes), lo[2] - 0.01)])
        if mesh.is_watertight and mesh.contains(foot).any():
            distance = 0.0
        if distance <= search and distance < gap:
            best, gap = base, distance
    if best is None:
        raise StructuralError(
            f"{element.name}: the bearing stands on no column, cap or support (nothing with bt:structuralRole "
            f"'column', 'cap' or 'support' within {search} m under it); add the pier or abutment under it"
        )
    return best


def _bearing_section(k_vertical: float, k_long: float, k_trans: float, height: float, e: float) -> SectionProperties:
    """A section giving a bearing member (fixed at the bottom, pinned at the top) the axial
    stiffness ``k_vertical`` and the horizontal stiffnesses ``k_long`` / ``k_trans`` (N/m)."""
    area = k_vertical * height / e
    iy = k_trans * height**3 / (3 * e)  # bending in the local z (= transverse) direction
    iz = k_long * height**3 / (3 * e)
    j = max(iy + iz, area * 1e-4) * 1e-3
    return SectionProperties(area, iy, iz, j, (0.0, 0.0), 0.0, height, np.zeros((0, 2)))


def _carriageway(elements: list[PhysicalElement], frame, builder: _Builder) -> float:
    """Width of the elements that carry traffic (ontology bt:carriesTraffic), else the deck width."""
    widths = []
    for element in elements:
        if element.spec.carries_traffic:
            t = frame.to_sth(element.vertices)[:, 1]
            widths.append(float(np.percentile(t, 99.5) - np.percentile(t, 0.5)))
    if widths:
        return max(widths)
    builder.notes.append("no element carries traffic in the ontology; traffic spread over the deck width")
    return builder.deck_width


# --- from an IFC model ---------------------------------------------------------------------


def elements_from_ifc(model, ontology: Ontology) -> list[PhysicalElement]:
    """Every IfcElement with a body whose class the ontology knows (by the provenance set's
    ElementClass, else by IFC class and predefined or object type), as a triangle mesh in
    model coordinates: IfcTriangulatedFaceSet bodies are read directly, other bodies are
    meshed by IfcOpenShell's geometry engine.

    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.model.config import ModelSettings
    >>> from bridgetwin.model.objects import build_model
    >>> from bridgetwin.model.ontology import load_ontology
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> model = build_model([ElementMesh(box.vertices, box.faces, "pier", 1)], load_ontology(), ModelSettings())
    >>> [(e.name, e.spec.key, len(e.faces)) for e in elements_from_ifc(model, load_ontology())]
    [('pier_1', 'pier', 12)]
    """
    found = []
    for product in model.by_type("IfcElement"):
        spec = _class_of(product, ontology)
        if spec is None or spec.structural_role is None or product.Representation is None:
            continue
        name = product.Tag or product.Name or f"#{product.id()}"
        vertices, faces = _tessellation(product, name)
        found.append(PhysicalElement(name, spec, vertices, faces, _accommodated(product)))
    return sorted(found, key=lambda e: e.name)


def _accommodated(product) -> tuple[bool, bool] | None:
    """(along, across) of Pset_BearingCommon.DisplacementAccommodated, or None."""
    import ifcopenshell.util.element

    values = ifcopenshell.util.element.get_psets(product).get("Pset_BearingCommon", {}).get("DisplacementAccommodated")
    if isinstance(values, (list, tuple)) and len(values) >= 2:
        return bool(values[0]), bool(values[1])
    return None


def _tessellation(product, name: str) -> tuple[np.ndarray, np.ndarray]:
    import ifcopenshell.geom
    import ifcopenshell.util.placement

    items = [
        item
        for rep in product.Representation.Representations
        if rep.RepresentationIdentifier == "Body"
        for item in rep.Items
    ]
    if items and all(item.is_a("IfcTriangulatedFaceSet") for item in items):
        with quiet_kernel():  # IfcOpenShell 0.9.0 prints a line per linear placement
            matrix = ifcopenshell.util.placement.get_local_placement(product.ObjectPlacement) if product.ObjectPlacement else np.eye(4)
        vertices, faces, offset = [], [], 0
        for item in items:
            points = np.asarray(item.Coordinates.CoordList, dtype=float)
            vertices.append(points @ matrix[:3, :3].T + matrix[:3, 3])
            faces.append(np.asarray(item.CoordIndex, dtype=np.int64) - 1 + offset)
            offset += len(points)
        return np.concatenate(vertices), np.concatenate(faces)
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    try:
        shape = ifcopenshell.geom.create_shape(settings, product)
    except RuntimeError as error:
        raise StructuralError(f"{name}: its geometry cannot be read ({error})") from None
    vertices = np.asarray(shape.geometry.verts, dtype=float).reshape(-1, 3)
    return vertices, np.asarray(shape.geometry.faces, dtype=np.int64).reshape(-1, 3)


def _class_of(product, ontology: Ontology) -> ElementClass | None:
    import ifcopenshell.util.element

    psets = ifcopenshell.util.element.get_psets(product)
    key = psets.get("BridgeTwin_Provenance", {}).get("ElementClass")
    if key and ontology.has_element(key):
        return ontology.element(key)
    predefined = getattr(product, "PredefinedType", None)
    for spec in ontology.elements:
        if product.is_a() == spec.ifc_class and predefined == spec.predefined_type:
            if spec.object_type is None or spec.object_type == product.ObjectType:
                return spec
    return None


def derive_from_ifc(model, ontology: Ontology | None = None, alignment: Alignment | None = None,
                    options: StructuralOptions | None = None, source: str = "model") -> AnalyticalModel:
    """The analytical model of an IFC bridge model (ifcopenshell.file). ``alignment`` is in
    the project CRS (the map conversion's origin is subtracted) or None.

    >>> import ifcopenshell
    >>> model = derive_from_ifc(ifcopenshell.open("out/bridge.ifc"))  # doctest: +SKIP
    >>> sorted({m.kind for m in model.members})  # doctest: +SKIP
    ['column', 'deck']
    """
    from bridgetwin.model.ontology import load_ontology

    ontology = ontology or load_ontology()
    elements = elements_from_ifc(model, ontology)
    if alignment is not None:
        alignment = Alignment(alignment.points - _map_origin(model))
    return derive_model(elements, ontology, alignment, options, source)


def _map_origin(model) -> np.ndarray:
    conversions = model.by_type("IfcMapConversion")
    if not conversions:
        return np.zeros(3)
    c = conversions[0]
    return np.array([c.Eastings, c.Northings, c.OrthogonalHeight or 0.0], dtype=float)


def elements_from_meshes(meshes, ontology: Ontology) -> list[PhysicalElement]:
    """Element meshes (core.ElementMesh, e.g. of the mesh stage) as physical elements; the
    ones whose class has no structural role are left out.

    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.model.ontology import load_ontology
    >>> column, tree = trimesh.creation.box((1.0, 1.0, 6.0)), trimesh.creation.icosphere()
    >>> meshes = [ElementMesh(column.vertices, column.faces, "pier", 1), ElementMesh(tree.vertices, tree.faces, "vegetation", 1)]
    >>> [e.name for e in elements_from_meshes(meshes, load_ontology())]  # vegetation carries nothing
    ['pier_1']
    """
    found = []
    for mesh in meshes:
        spec = ontology.element(mesh.class_name)
        if spec.structural_role is not None:
            found.append(PhysicalElement(mesh.name, spec, mesh.vertices, mesh.faces))
    return sorted(found, key=lambda e: e.name)
