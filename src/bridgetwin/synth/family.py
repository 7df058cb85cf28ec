"""A family of bridge types: the parameters of each part as a small frozen dataclass,
named presets, and a seeded random draw from the whole family.

A :class:`FamilyParams` is one bridge: its :class:`Geometry` (spans, plan radius, skew,
grade, cross-fall), one deck (:class:`BeamSlabDeck`, :class:`BoxDeck` or
:class:`SlabDeck`), one pier type for every pier (:class:`BentPier`,
:class:`HammerheadPier`, :class:`ColumnPier` or :class:`WallPier`), the
:class:`Abutment` at both ends and one barrier (:class:`Railing`, :class:`Parapet` or :class:`Guardrail`) on
both deck edges. Every part names the ontology class (``bt:key``) its elements are
labelled with, so which element is which is data, not code. Metres, degrees, percent.

Frame: station σ = 0 at the start of the superstructure, offset t (right positive),
height h above the axis (the deck top centreline). The deck top has a crown with
``cross_fall_percent`` to both edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass, replace

import numpy as np

from bridgetwin.core.config import coerce, parse_assignments
from bridgetwin.core.errors import ParameterError


def _check(where: str, name: str, value, low=None, high=None, integer: bool = False) -> None:
    """ParameterError naming ``where.name`` unless ``low <= value <= high``."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if integer:
        ok = ok and isinstance(value, int)
    if ok and low is not None:
        ok = value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        bounds = f"in [{low}, {high}]" if high is not None else f">= {low}"
        kind = "an integer" if integer else "a number"
        raise ParameterError(f"bridge parameter '{where}.{name}': must be {kind} {bounds}, got {value!r}")


def _choice(where: str, name: str, value, options: tuple[str, ...]) -> None:
    if value not in options:
        raise ParameterError(f"bridge parameter '{where}.{name}': must be one of {', '.join(options)}, got {value!r}")


_KEYS: set[str] | None = None


def ontology_keys() -> set[str]:
    """The element class keys of the default ontology (read once)."""
    global _KEYS
    if _KEYS is None:
        from bridgetwin.model.ontology import load_ontology

        _KEYS = {element.key for element in load_ontology().elements}
    return _KEYS


def _class(where: str, name: str, value: str) -> None:
    if value not in ontology_keys():
        raise ParameterError(
            f"bridge parameter '{where}.{name}': '{value}' is not a class of the ontology; "
            f"use one of {', '.join(sorted(ontology_keys()))}"
        )


# --- geometry -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Geometry:
    """Spans and alignment.

    spans : span lengths between support axes, metres (1-8 spans, 20-400 m in all)
    radius : plan radius, metres; inf = straight, > 0 curves left, < 0 right (|R| >= 150)
    skew_deg : angle of every support line (piers and abutments) against the axis normal
    grade_percent : longitudinal grade of the axis (rise per 100 m)
    cross_fall_percent : fall of the deck top from the axis to both edges
    height : deck top above the valley floor at mid-length, metres
    heading_deg : direction of travel at the start, counter-clockwise from east
    end_distance : superstructure end to the abutment support axis, metres
    """

    spans: tuple[float, ...] = (30.0, 35.0, 30.0)
    radius: float = math.inf
    skew_deg: float = 0.0
    grade_percent: float = 1.0
    cross_fall_percent: float = 2.5
    height: float = 9.0
    heading_deg: float = 20.0
    end_distance: float = 0.5

    def __post_init__(self) -> None:
        w = "geometry"
        spans = tuple(float(s) for s in self.spans)
        object.__setattr__(self, "spans", spans)
        if not 1 <= len(spans) <= 8:
            raise ParameterError(f"bridge parameter '{w}.spans': 1-8 spans, got {len(spans)}")
        for s in spans:
            _check(w, "spans", s, 10.0, 120.0)
        if not 20.0 <= sum(spans) <= 400.0:
            raise ParameterError(f"bridge parameter '{w}.spans': the spans add up to {sum(spans):.1f} m; "
                                 "give 20-400 m")
        if math.isnan(self.radius) or (math.isfinite(self.radius) and abs(self.radius) < 150.0):
            raise ParameterError(f"bridge parameter '{w}.radius': |radius| must be >= 150 m (inf = straight), "
                                 f"got {self.radius}")
        _check(w, "skew_deg", self.skew_deg, -30.0, 30.0)
        _check(w, "grade_percent", self.grade_percent, -6.0, 6.0)
        _check(w, "cross_fall_percent", self.cross_fall_percent, 0.0, 4.0)
        _check(w, "height", self.height, 4.0, 60.0)
        _check(w, "heading_deg", self.heading_deg, -360.0, 360.0)
        _check(w, "end_distance", self.end_distance, 0.2, 2.0)

    @property
    def length(self) -> float:
        """Superstructure length: the spans plus the end distance at both ends, metres."""
        return sum(self.spans) + 2.0 * self.end_distance

    @property
    def support_stations(self) -> tuple[float, ...]:
        """σ of every support axis (abutment, piers, abutment), metres."""
        e = self.end_distance
        return (e, *(e + float(x) for x in np.cumsum(self.spans)))


# --- decks --------------------------------------------------------------------------------


@dataclass(frozen=True)
class BeamSlabDeck:
    """A slab on 2-8 longitudinal girders: T-girders (no flanges), precast I-girders
    (bottom flange) or steel plate girders (thin web, both flanges) of a composite deck.

    width : slab width, metres; slab_thickness : metres
    girders : number of girders; overhang : slab edge beyond the outer girder axes
    girder_depth : girder height below the slab soffit (at the crown), metres
    web_width : web thickness; top_flange, bottom_flange : (width, thickness), (0, 0) = none
    slab_class, girder_class : ontology classes
    """

    width: float = 11.0
    slab_thickness: float = 0.3
    girders: int = 4
    overhang: float = 1.3
    girder_depth: float = 1.3
    web_width: float = 0.4
    top_flange: tuple[float, float] = (0.0, 0.0)
    bottom_flange: tuple[float, float] = (0.0, 0.0)
    slab_class: str = "deck_slab"
    girder_class: str = "girder"

    def __post_init__(self) -> None:
        w = "deck"
        _check(w, "width", self.width, 6.0, 30.0)
        _check(w, "slab_thickness", self.slab_thickness, 0.15, 0.5)
        _check(w, "girders", self.girders, 2, 8, integer=True)
        _check(w, "girder_depth", self.girder_depth, 0.5, 3.0)
        _check(w, "web_width", self.web_width, 0.01, 0.8)
        object.__setattr__(self, "top_flange", tuple(float(v) for v in self.top_flange))
        object.__setattr__(self, "bottom_flange", tuple(float(v) for v in self.bottom_flange))
        for name in ("top_flange", "bottom_flange"):
            width, thick = getattr(self, name)
            _check(w, name, width, 0.0, 1.5)
            _check(w, name, thick, 0.0, 0.4)
            if width > 0 and (width <= self.web_width or thick <= 0):
                raise ParameterError(f"bridge parameter 'deck.{name}': a flange must be wider than the web "
                                     "and thicker than 0, or (0, 0)")
        if self.top_flange[1] + self.bottom_flange[1] > 0.6 * self.girder_depth:
            raise ParameterError("bridge parameter 'deck.girder_depth': leaves no web between the flanges")
        _check(w, "overhang", self.overhang, 0.3, 3.0)
        if self.spacing < max(self.web_width, *self.top_flange[:1], *self.bottom_flange[:1]) + 0.5:
            raise ParameterError(f"bridge parameter 'deck.girders': {self.girders} girders at "
                                 f"{self.spacing:.2f} m do not fit under a {self.width} m slab")
        _class(w, "slab_class", self.slab_class)
        _class(w, "girder_class", self.girder_class)

    @property
    def spacing(self) -> float:
        """Distance between girder axes, metres."""
        return (self.width - 2 * self.overhang) / (self.girders - 1)

    @property
    def depth(self) -> float:
        """Deck top (crown) to girder bottom, metres."""
        return self.slab_thickness + self.girder_depth

    @property
    def bottom_half_width(self) -> float:
        """|t| of the outermost point of the girder bottoms, metres."""
        reach = max(self.web_width, self.bottom_flange[0]) / 2
        return self.width / 2 - self.overhang + reach


@dataclass(frozen=True)
class BoxDeck:
    """A concrete box girder with ``cells`` cells (inclined outer webs, vertical inner
    webs) and cantilever slabs.

    width : top slab width; depth : crown to bottom; bottom_width : bottom slab width
    web_flare : horizontal outward lean of an outer web from bottom to top
    web_thickness, top_thickness, bottom_thickness, haunch : metres
    cantilever_root, cantilever_tip : cantilever slab depth at the web and at the edge
    box_class : ontology class
    """

    width: float = 12.0
    depth: float = 2.2
    cells: int = 2
    bottom_width: float = 7.0
    web_flare: float = 0.6
    web_thickness: float = 0.4
    top_thickness: float = 0.28
    bottom_thickness: float = 0.22
    haunch: float = 0.25
    cantilever_root: float = 0.45
    cantilever_tip: float = 0.22
    box_class: str = "box_girder"

    def __post_init__(self) -> None:
        w = "deck"
        _check(w, "width", self.width, 6.0, 30.0)
        _check(w, "depth", self.depth, 1.2, 5.0)
        _check(w, "cells", self.cells, 1, 4, integer=True)
        _check(w, "bottom_width", self.bottom_width, 2.0, 20.0)
        _check(w, "web_flare", self.web_flare, 0.0, 2.0)
        for name in ("web_thickness", "top_thickness", "bottom_thickness"):
            _check(w, name, getattr(self, name), 0.15, 0.8)
        _check(w, "haunch", self.haunch, 0.0, 0.6)
        _check(w, "cantilever_tip", self.cantilever_tip, 0.15, 0.6)
        _check(w, "cantilever_root", self.cantilever_root, self.cantilever_tip, 1.0)
        if self.bottom_width / 2 + self.web_flare > self.width / 2 - 0.8:
            raise ParameterError("bridge parameter 'deck.bottom_width': the webs must meet the top slab "
                                 "0.8 m inside the deck edge; narrow the bottom or reduce web_flare")
        if self.cell_width < 1.0 + 2 * self.haunch:
            raise ParameterError(f"bridge parameter 'deck.cells': {self.cells} cells are narrower than 1 m "
                                 "plus the haunches; use fewer cells or a wider bottom")
        if self.depth - self.top_thickness - self.bottom_thickness < 0.6 + self.haunch:
            raise ParameterError("bridge parameter 'deck.depth': the cells would be lower than 0.6 m")
        if self.cantilever_root >= self.depth - self.bottom_thickness - 0.4:
            raise ParameterError("bridge parameter 'deck.cantilever_root': leaves no web; deepen the box")
        _class(w, "box_class", self.box_class)

    @property
    def cell_width(self) -> float:
        """Width of a cell at the bottom slab, metres."""
        inner = self.bottom_width - 2 * self.web_thickness - (self.cells - 1) * self.web_thickness
        return inner / self.cells

    @property
    def bottom_half_width(self) -> float:
        return self.bottom_width / 2


@dataclass(frozen=True)
class SlabDeck:
    """A solid or voided concrete slab with chamfered cantilever edges.

    width : top width; depth : crown to soffit; edge_thickness : depth at the edges;
    cantilever : horizontal reach of the edge cantilevers beyond the soffit
    voids : round voids along the slab (0 = solid), evenly across the soffit width, ending
    ``void_end`` before the slab ends (closed inside); void_diameter : metres
    slab_class : ontology class
    """

    width: float = 10.0
    depth: float = 0.9
    edge_thickness: float = 0.35
    cantilever: float = 1.2
    voids: int = 0
    void_diameter: float = 0.5
    void_end: float = 1.5
    slab_class: str = "deck_slab"

    def __post_init__(self) -> None:
        w = "deck"
        _check(w, "width", self.width, 5.0, 30.0)
        _check(w, "depth", self.depth, 0.4, 2.0)
        _check(w, "edge_thickness", self.edge_thickness, 0.2, self.depth)
        _check(w, "cantilever", self.cantilever, 0.0, self.width / 2 - 1.5)
        _check(w, "voids", self.voids, 0, 20, integer=True)
        if self.voids:
            _check(w, "void_diameter", self.void_diameter, 0.2, self.depth - 0.25)
            _check(w, "void_end", self.void_end, 0.5, 5.0)
        if self.voids and self.voids * (self.void_diameter + 0.15) > 2 * self.bottom_half_width - 0.3:
            raise ParameterError(f"bridge parameter 'deck.voids': {self.voids} voids of {self.void_diameter} m "
                                 "do not fit across the slab; use fewer or smaller voids")
        _class(w, "slab_class", self.slab_class)

    @property
    def bottom_half_width(self) -> float:
        return self.width / 2 - self.cantilever


Deck = BeamSlabDeck | BoxDeck | SlabDeck


# --- piers --------------------------------------------------------------------------------


@dataclass(frozen=True)
class BentPier:
    """A multicolumn bent: 2-5 columns under a cap beam across the axis.

    columns : number; column_shape : "round" or "rectangular"; column_size : diameter or
    edge across the axis; column_thickness : edge along the axis (rectangular)
    cap_depth, cap_width : cap height and its thickness along the axis
    cap_overhang : cap end beyond the outermost girder bottom, metres
    column_class, cap_class : ontology classes (cap_class = column_class makes the cap and
    its columns one element)
    """

    columns: int = 3
    column_shape: str = "round"
    column_size: float = 1.0
    column_thickness: float = 1.0
    cap_depth: float = 1.1
    cap_width: float = 1.4
    cap_overhang: float = 0.4
    column_class: str = "pier"
    cap_class: str = "pier_cap"

    def __post_init__(self) -> None:
        w = "pier"
        _check(w, "columns", self.columns, 2, 5, integer=True)
        _choice(w, "column_shape", self.column_shape, ("round", "rectangular"))
        _check(w, "column_size", self.column_size, 0.4, 3.0)
        _check(w, "column_thickness", self.column_thickness, 0.4, 3.0)
        _check(w, "cap_depth", self.cap_depth, 0.5, 3.0)
        _check(w, "cap_width", self.cap_width, 0.6, 4.0)
        _check(w, "cap_overhang", self.cap_overhang, 0.0, 2.0)
        along = self.column_size if self.column_shape == "round" else self.column_thickness
        if along > self.cap_width:
            raise ParameterError("bridge parameter 'pier.cap_width': must be at least the column's size along the axis")
        _class(w, "column_class", self.column_class)
        _class(w, "cap_class", self.cap_class)


@dataclass(frozen=True)
class HammerheadPier:
    """One column with a cantilevered head.

    column_shape : "round" or "rectangular"; column_size : diameter or edge across;
    column_thickness : edge along the axis (rectangular)
    head_depth, head_tip_depth : head height at the column and at its ends, metres
    head_width : head thickness along the axis; head_overhang : head end beyond the
    outermost superstructure bottom point
    column_class, head_class : ontology classes (the same = the head is part of the pier)
    """

    column_shape: str = "round"
    column_size: float = 2.2
    column_thickness: float = 1.6
    head_depth: float = 1.8
    head_tip_depth: float = 0.9
    head_width: float = 2.2
    head_overhang: float = 0.3
    column_class: str = "pier"
    head_class: str = "pier"

    def __post_init__(self) -> None:
        w = "pier"
        _choice(w, "column_shape", self.column_shape, ("round", "rectangular"))
        _check(w, "column_size", self.column_size, 0.6, 5.0)
        _check(w, "column_thickness", self.column_thickness, 0.6, 5.0)
        _check(w, "head_depth", self.head_depth, 0.6, 4.0)
        _check(w, "head_tip_depth", self.head_tip_depth, 0.3, self.head_depth)
        _check(w, "head_width", self.head_width, 0.6, 5.0)
        _check(w, "head_overhang", self.head_overhang, 0.0, 2.0)
        along = self.column_size if self.column_shape == "round" else self.column_thickness
        if along > self.head_width:
            raise ParameterError("bridge parameter 'pier.head_width': must be at least the column's size along the axis")
        _class(w, "column_class", self.column_class)
        _class(w, "head_class", self.head_class)


@dataclass(frozen=True)
class ColumnPier:
    """One round or rectangular column straight under the superstructure.

    shape : "round" or "rectangular"; size : diameter or edge across; thickness : edge
    along the axis (rectangular); column_class
    """

    shape: str = "round"
    size: float = 2.0
    thickness: float = 1.5
    column_class: str = "pier"

    def __post_init__(self) -> None:
        w = "pier"
        _choice(w, "shape", self.shape, ("round", "rectangular"))
        _check(w, "size", self.size, 0.6, 8.0)
        _check(w, "thickness", self.thickness, 0.6, 5.0)
        _class(w, "column_class", self.column_class)


@dataclass(frozen=True)
class WallPier:
    """A wall across the axis with rounded ends.

    width : across the axis (0 = the superstructure bottom width less 0.2 m); thickness :
    along the axis; rounded : semicircular ends; column_class
    """

    width: float = 0.0
    thickness: float = 1.0
    rounded: bool = True
    column_class: str = "pier"

    def __post_init__(self) -> None:
        w = "pier"
        _check(w, "width", self.width, 0.0, 30.0)
        _check(w, "thickness", self.thickness, 0.4, 4.0)
        _class(w, "column_class", self.column_class)


Pier = BentPier | HammerheadPier | ColumnPier | WallPier


# --- abutments and barriers ---------------------------------------------------------------


@dataclass(frozen=True)
class Abutment:
    """The abutment at both ends: a seat (stem) under the superstructure end, a back
    (curtain) wall from the seat up to the road, two wing walls behind it (parallel to the
    axis or flared outwards) and an approach slab between them.

    gap : superstructure end to the back wall
    back_thickness : back wall thickness along the axis
    seat_front : seat front face beyond the superstructure end (towards the span)
    ground_drop : natural ground below the seat top in front of the abutment
    wing_length, wing_thickness, wing_flare_deg : wing walls (0 degrees = parallel)
    approach_length, approach_thickness : approach slab
    embedment : depth of every foundation bottom below the lowest ground under it
    seat_class, back_class, wing_class, approach_class : ontology classes (seat_class =
    back_class makes the seat and back wall one element)
    """

    gap: float = 0.05
    back_thickness: float = 0.4
    seat_front: float = 1.2
    ground_drop: float = 1.5
    wing_length: float = 6.0
    wing_thickness: float = 0.5
    wing_flare_deg: float = 0.0
    approach_length: float = 5.0
    approach_thickness: float = 0.3
    embedment: float = 1.0
    seat_class: str = "abutment"
    back_class: str = "back_wall"
    wing_class: str = "wing_wall"
    approach_class: str = "approach_slab"

    def __post_init__(self) -> None:
        w = "abutment"
        _check(w, "gap", self.gap, 0.0, 0.5)
        _check(w, "back_thickness", self.back_thickness, 0.25, 1.5)
        _check(w, "ground_drop", self.ground_drop, 0.5, 5.0)
        _check(w, "wing_length", self.wing_length, 2.0, 15.0)
        _check(w, "wing_thickness", self.wing_thickness, 0.5, 1.2)
        _check(w, "wing_flare_deg", self.wing_flare_deg, 0.0, 45.0)
        _check(w, "approach_length", self.approach_length, 2.0, 10.0)
        _check(w, "approach_thickness", self.approach_thickness, 0.2, 0.6)
        _check(w, "embedment", self.embedment, 0.2, 5.0)
        for name in ("seat_class", "back_class", "wing_class", "approach_class"):
            _class(w, name, getattr(self, name))

    def check_seat(self, end_distance: float) -> None:
        if self.seat_front < end_distance + 0.3:
            raise ParameterError("bridge parameter 'abutment.seat_front': the seat must reach 0.3 m beyond "
                                 "the support axis (geometry.end_distance)")


@dataclass(frozen=True)
class Railing:
    """A steel railing on each deck edge: posts every ``post_spacing`` and ``rails``
    horizontal rails, the top one ``height`` above the deck.

    inset : post axis inside the deck edge; post_size : square post edge; rail_size :
    square rail edge; barrier_class
    """

    height: float = 1.1
    post_spacing: float = 2.5
    post_size: float = 0.12
    rail_size: float = 0.10
    rails: int = 2
    inset: float = 0.25
    barrier_class: str = "railing"

    def __post_init__(self) -> None:
        w = "barrier"
        _check(w, "height", self.height, 0.6, 2.0)
        _check(w, "post_spacing", self.post_spacing, 1.0, 5.0)
        _check(w, "post_size", self.post_size, 0.05, 0.3)
        _check(w, "rail_size", self.rail_size, 0.04, 0.3)
        _check(w, "rails", self.rails, 1, 4, integer=True)
        _check(w, "inset", self.inset, self.post_size / 2 + 0.02, 1.0)
        _class(w, "barrier_class", self.barrier_class)


@dataclass(frozen=True)
class Parapet:
    """A solid concrete parapet on each deck edge (trapezoid, outer face vertical).

    height : above the deck; base_width, top_width : metres; barrier_class
    """

    height: float = 0.9
    base_width: float = 0.5
    top_width: float = 0.25
    barrier_class: str = "guardrail"

    def __post_init__(self) -> None:
        w = "barrier"
        _check(w, "height", self.height, 0.5, 1.6)
        _check(w, "base_width", self.base_width, 0.2, 1.0)
        _check(w, "top_width", self.top_width, 0.1, self.base_width)
        _class(w, "barrier_class", self.barrier_class)


@dataclass(frozen=True)
class Guardrail:
    """A steel guardrail on each deck edge: posts every ``post_spacing`` with a beam on
    their road side.

    height : post top above the deck; post_size : square post edge; beam_height,
    beam_depth : the beam's height and its depth across; beam_top : beam top below the
    post top; inset : post axis inside the deck edge; barrier_class
    """

    height: float = 0.75
    post_spacing: float = 2.0
    post_size: float = 0.14
    beam_height: float = 0.31
    beam_depth: float = 0.08
    beam_top: float = 0.0
    inset: float = 0.4
    barrier_class: str = "guardrail"

    def __post_init__(self) -> None:
        w = "barrier"
        _check(w, "height", self.height, 0.5, 1.2)
        _check(w, "post_spacing", self.post_spacing, 1.0, 4.0)
        _check(w, "post_size", self.post_size, 0.08, 0.3)
        _check(w, "beam_height", self.beam_height, 0.1, self.height - 0.1)
        _check(w, "beam_depth", self.beam_depth, 0.03, 0.3)
        _check(w, "beam_top", self.beam_top, 0.0, self.height - self.beam_height)
        _check(w, "inset", self.inset, self.post_size / 2 + self.beam_depth + 0.05, 1.5)
        _class(w, "barrier_class", self.barrier_class)


Barrier = Railing | Parapet | Guardrail


# --- the bridge ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FamilyParams:
    """One bridge of the family. Placement in metres, CRS; parts as above.

    terrain_margin : the ground reaches this far beyond the deck and the wing walls
    terrain_roughness : amplitude of random ground undulation, metres
    terrain_step : coarse grid step of the ground surface (finer at the abutments)
    mesh_step : longest edge of the truth meshes along the axis, metres
    circle_segments : polygon segments of round columns
    """

    name: str = "beam-slab"
    crs: str = "EPSG:2056"
    origin_e: float = 2_600_000.0
    origin_n: float = 1_200_000.0
    valley_elevation: float = 450.0
    geometry: Geometry = field(default_factory=Geometry)
    deck: Deck = field(default_factory=BeamSlabDeck)
    pier: Pier = field(default_factory=BentPier)
    abutment: Abutment = field(default_factory=Abutment)
    barrier: Barrier = field(default_factory=Railing)
    terrain_margin: float = 30.0
    terrain_roughness: float = 0.3
    terrain_step: float = 2.0
    mesh_step: float = 2.0
    circle_segments: int = 32

    def __post_init__(self) -> None:
        w = "bridge"
        _check(w, "terrain_margin", self.terrain_margin, 10.0, 100.0)
        _check(w, "terrain_roughness", self.terrain_roughness, 0.0, self.abutment.ground_drop / 3)
        _check(w, "terrain_step", self.terrain_step, 0.5, 5.0)
        _check(w, "mesh_step", self.mesh_step, 0.5, 5.0)
        _check(w, "circle_segments", self.circle_segments, 8, 128, integer=True)
        g = self.geometry
        self.abutment.check_seat(g.end_distance)
        if math.isfinite(g.radius) and abs(g.radius) < 3 * (self.deck.width + self.abutment.wing_length):
            raise ParameterError(f"bridge parameter 'geometry.radius': {g.radius} m is too tight for this deck")
        depth = self.deck.depth
        if g.height < depth + self.abutment.ground_drop + 2.0:
            raise ParameterError("bridge parameter 'geometry.height': the piers would be shorter than 2 m; "
                                 "raise the deck")
        if len(g.spans) > 1:
            top = g.height - depth - head_depth(self.pier)
            if top < 2.0 + self.abutment.ground_drop:
                raise ParameterError("bridge parameter 'geometry.height': the pier columns would be shorter "
                                     "than 2 m under their cap; raise the deck or lower the cap")
        if isinstance(self.pier, ColumnPier) and isinstance(self.deck, BeamSlabDeck):
            raise ParameterError("bridge parameter 'pier': girders need a cap or head; use a bent or a hammerhead")
        if isinstance(self.pier, BentPier) and self.pier.columns > 1:
            reach = self.deck.bottom_half_width + self.pier.cap_overhang
            if 2 * reach < self.pier.columns * (self.pier.column_size + 0.5):
                raise ParameterError(f"bridge parameter 'pier.columns': {self.pier.columns} columns do not fit "
                                     "under the cap; use fewer or thinner columns")

    # what the CLI and truth.json report
    @property
    def length(self) -> float:
        return self.geometry.length

    @property
    def spans(self) -> int:
        return len(self.geometry.spans)

    @property
    def radius(self) -> float:
        return self.geometry.radius


def deck_classes(p: FamilyParams) -> list[str]:
    """The ontology classes of the deck's elements (slab first)."""
    d = p.deck
    if isinstance(d, BeamSlabDeck):
        return [d.slab_class, d.girder_class]
    if isinstance(d, BoxDeck):
        return [d.box_class]
    return [d.slab_class]


def part_classes(p: FamilyParams) -> dict[str, list[str]]:
    """Ontology classes per part: "deck", "pier" (column first, then cap or head),
    "abutment" (seat, back wall, wing wall, approach slab), "barrier"."""
    pier = p.pier
    column = pier.column_class
    cap = getattr(pier, "cap_class", None) or getattr(pier, "head_class", None) or column
    a = p.abutment
    return {
        "deck": deck_classes(p),
        "pier": list(dict.fromkeys([column, cap])),
        "abutment": [a.seat_class, a.back_class, a.wing_class, a.approach_class],
        "barrier": [p.barrier.barrier_class],
    }


def head_depth(pier) -> float:
    """Height of a pier's cap or head under the superstructure (0 without), metres."""
    if isinstance(pier, BentPier):
        return pier.cap_depth
    if isinstance(pier, HammerheadPier):
        return pier.head_depth
    return 0.0


#: The named bridge types. ``beam-slab`` and ``box-2cell`` are the two types of the
#: third-party check (THIRD-PARTY-CHECK.md), ``*-check`` the same labelled with its
#: classes; the others cover the rest of the family.
FAMILY_PRESETS: dict[str, FamilyParams] = {
    "beam-slab": FamilyParams(),
    "box-2cell": FamilyParams(
        name="box-2cell",
        geometry=Geometry(spans=(32.0, 40.0, 32.0), height=12.0, heading_deg=-35.0, grade_percent=-1.5),
        deck=BoxDeck(),
        pier=HammerheadPier(),
    ),
    "slab-wall": FamilyParams(
        name="slab-wall",
        geometry=Geometry(spans=(18.0, 22.0, 18.0), height=7.0, skew_deg=20.0, grade_percent=2.0),
        deck=SlabDeck(),
        pier=WallPier(width=0.0, thickness=0.9),
        abutment=Abutment(wing_flare_deg=30.0, wing_length=5.0),
        barrier=Parapet(),
    ),
    "composite-curved": FamilyParams(
        name="composite-curved",
        geometry=Geometry(spans=(40.0, 50.0, 40.0), radius=400.0, height=14.0, grade_percent=4.0,
                          heading_deg=60.0),
        deck=BeamSlabDeck(width=12.0, slab_thickness=0.25, girders=3, overhang=1.5, girder_depth=1.8,
                          web_width=0.02, top_flange=(0.5, 0.04), bottom_flange=(0.7, 0.05)),
        pier=HammerheadPier(column_shape="rectangular", column_size=3.0, column_thickness=1.5,
                            head_width=1.8, head_class="pier_cap"),
        abutment=Abutment(seat_class="back_wall", wing_flare_deg=20.0),
    ),
    "box-column": FamilyParams(
        name="box-column",
        geometry=Geometry(spans=(45.0, 60.0, 45.0), radius=-600.0, height=18.0, skew_deg=10.0,
                          grade_percent=-3.0),
        deck=BoxDeck(cells=1, width=11.0, bottom_width=5.5, depth=2.6),
        pier=ColumnPier(shape="round", size=3.0),
        barrier=Parapet(),
    ),
    # the two types of the third-party check, labelled as it labels them: girders are part
    # of the deck slab, a cap or head part of the pier, the seat part of the back wall
    "beam-slab-check": FamilyParams(
        name="beam-slab-check",
        geometry=Geometry(spans=(28.0, 34.0, 28.0)),
        deck=BeamSlabDeck(girder_class="deck_slab"),
        pier=BentPier(cap_class="pier"),
        abutment=Abutment(seat_class="back_wall"),
    ),
    "box-2cell-check": FamilyParams(
        name="box-2cell-check",
        geometry=Geometry(spans=(30.0, 38.0, 30.0), height=11.0, heading_deg=-35.0, grade_percent=-1.5),
        deck=BoxDeck(),
        pier=HammerheadPier(),
        abutment=Abutment(seat_class="back_wall"),
    ),
}


# --- overrides ----------------------------------------------------------------------------


def apply_family_overrides(params: FamilyParams, overrides: list[str] | dict[str, str]) -> FamilyParams:
    """``params`` with ``part.field=value`` overrides, e.g. ``deck.girders=5``,
    ``geometry.spans=30,40`` or ``terrain_roughness=0.1``; an unknown key raises
    :class:`ParameterError` naming it."""
    table = overrides if isinstance(overrides, dict) else parse_assignments(list(overrides), "--set")
    import typing

    for key, value in table.items():
        part, _, name = key.replace("-", "_").rpartition(".")
        owner = getattr(params, part, None) if part else params
        if part and not is_dataclass(owner):
            raise ParameterError(f"bridge parameter '{key}': no part '{part}'; parts: geometry, deck, pier, "
                                 "abutment, barrier")
        known = {f.name for f in fields(owner)}
        if name not in known:
            raise ParameterError(f"bridge parameter '{key}': unknown; known in {part or 'bridge'}: "
                                 f"{', '.join(sorted(known))}")
        hint = typing.get_type_hints(type(owner))[name]
        if isinstance(value, str) and typing.get_origin(hint) is tuple:
            value = [v for v in value.replace(";", ",").split(",") if v.strip()]
        new = replace(owner, **{name: coerce(value, hint, f"bridge parameter '{key}'")})
        params = replace(params, **{part: new}) if part else new
    return params


# --- random draw --------------------------------------------------------------------------


def _spans(rng: np.random.Generator) -> tuple[float, ...]:
    count = int(rng.integers(1, 9))
    spans = np.round(rng.uniform(20.0, 45.0, count), 1)
    if count >= 3:  # end spans shorter, as designed
        spans[0] = spans[-1] = round(0.8 * spans[1], 1)
    while spans.sum() > 400.0:
        spans = np.round(spans * 0.95, 1)
    if spans.sum() < 20.0:
        spans = np.round(spans * 20.5 / spans.sum(), 1)
    return tuple(float(s) for s in np.maximum(spans, 12.0))


def random_params(seed: int) -> FamilyParams:
    """A bridge drawn from the whole family with generator ``seed``: deck, pier, abutment
    and barrier types and their dimensions, spans, curvature, skew and grade. The same
    seed gives the same bridge; every drawn bridge passes validation."""
    rng = np.random.default_rng(seed)
    kind = str(rng.choice(["beam_slab", "beam_slab", "box", "box", "slab", "composite"]))
    radius = math.inf if rng.random() < 0.6 else float(rng.choice([-1, 1]) * rng.uniform(250, 1500))
    spans = _spans(rng)
    skew = float(np.round(rng.uniform(0, 30) if rng.random() < 0.4 else 0.0, 1))
    geometry_args = dict(spans=spans, radius=round(radius, 1) if math.isfinite(radius) else radius,
                         skew_deg=skew, grade_percent=float(np.round(rng.uniform(-6, 6), 2)),
                         cross_fall_percent=2.5, heading_deg=float(np.round(rng.uniform(0, 360), 1)))
    if kind in ("beam_slab", "composite"):
        width = float(np.round(rng.uniform(8.0, 16.0), 1))
        girders = int(rng.integers(2, 9))
        overhang = float(np.round(rng.uniform(0.8, 1.6), 2))
        while girders > 2 and (width - 2 * overhang) / (girders - 1) < 1.6:
            girders -= 1
        if kind == "beam_slab":
            bottom = (0.0, 0.0) if rng.random() < 0.6 else (float(np.round(rng.uniform(0.6, 0.9), 2)), 0.2)
            deck = BeamSlabDeck(width=width, slab_thickness=float(np.round(rng.uniform(0.22, 0.32), 2)),
                                girders=girders, overhang=overhang,
                                girder_depth=float(np.round(rng.uniform(1.0, 1.8), 2)),
                                web_width=float(np.round(rng.uniform(0.3, 0.5), 2)), bottom_flange=bottom)
        else:
            deck = BeamSlabDeck(width=width, slab_thickness=0.25, girders=min(girders, 5), overhang=overhang,
                                girder_depth=float(np.round(rng.uniform(1.2, 2.2), 2)), web_width=0.02,
                                top_flange=(0.5, 0.04), bottom_flange=(float(np.round(rng.uniform(0.5, 0.8), 2)), 0.05))
    elif kind == "box":
        cells = int(rng.integers(1, 4))
        width = float(np.round(rng.uniform(10.0, 16.0), 1))
        bottom = float(np.round(min(width - 4.0, rng.uniform(4.5, 3.5 + 2.2 * cells)), 1))
        tw = BoxDeck.web_thickness
        while cells > 1 and (bottom - (cells + 1) * tw) / cells < 1.6:
            cells -= 1
        deck = BoxDeck(width=width, bottom_width=bottom, cells=cells, depth=float(np.round(rng.uniform(1.8, 3.0), 2)),
                       web_flare=float(np.round(rng.uniform(0.0, 0.8), 2)))
    else:
        width = float(np.round(rng.uniform(7.0, 14.0), 1))
        depth = float(np.round(rng.uniform(0.6, 1.2), 2))
        cantilever = float(np.round(rng.uniform(0.5, 1.8), 2))
        voids, diameter = 0, 0.5
        if rng.random() < 0.5:  # a voided slab
            diameter = float(np.round(min(depth - 0.3, rng.uniform(0.35, 0.6)), 2))
            voids = int((width - 2 * cantilever - 0.6) // (diameter + 0.35))
        deck = SlabDeck(width=width, depth=depth, cantilever=cantilever, voids=max(voids, 0),
                        void_diameter=max(diameter, 0.2))
    depth = deck.depth
    # piers that suit the deck
    if isinstance(deck, BeamSlabDeck):
        pier_kind = str(rng.choice(["bent", "bent", "hammerhead"]))
    elif isinstance(deck, BoxDeck):
        pier_kind = str(rng.choice(["hammerhead", "column", "wall"]))
    else:
        pier_kind = str(rng.choice(["bent", "column", "wall"]))
    cap_class = str(rng.choice(["pier", "pier_cap"]))
    shape = str(rng.choice(["round", "rectangular"]))
    if pier_kind == "bent":
        reach = deck.bottom_half_width + 0.4
        columns = int(min(rng.integers(2, 5), max(2, int(2 * reach // 2.5))))
        size = float(np.round(rng.uniform(0.7, 1.2), 2))
        pier = BentPier(columns=columns, column_shape=shape, column_size=size, column_thickness=size,
                        cap_depth=float(np.round(rng.uniform(0.9, 1.4), 2)), cap_width=float(np.round(size + rng.uniform(0.2, 0.6), 2)),
                        cap_class=cap_class)
    elif pier_kind == "hammerhead":
        size = float(np.round(rng.uniform(1.5, 2.8), 2))
        pier = HammerheadPier(column_shape=shape, column_size=size, column_thickness=float(np.round(min(size, 1.8), 2)),
                              head_depth=float(np.round(rng.uniform(1.4, 2.2), 2)), head_tip_depth=0.8,
                              head_width=float(np.round(max(size if shape == "round" else min(size, 1.8), 1.6) + 0.2, 2)),
                              head_class=cap_class)
    elif pier_kind == "column":
        half = deck.bottom_half_width
        size = float(np.round(min(2 * half - 0.4, rng.uniform(1.5, 3.5)), 2))
        pier = ColumnPier(shape=shape, size=size, thickness=float(np.round(min(size, rng.uniform(1.2, 2.0)), 2)))
    else:
        pier = WallPier(width=0.0, thickness=float(np.round(rng.uniform(0.7, 1.3), 2)), rounded=bool(rng.random() < 0.5))
    head = head_depth(pier)
    abutment = Abutment(
        seat_class=str(rng.choice(["abutment", "back_wall"])),
        back_thickness=float(np.round(rng.uniform(0.3, 0.6), 2)),
        wing_length=float(np.round(rng.uniform(4.0, 8.0), 1)),
        wing_thickness=float(np.round(rng.uniform(0.5, 0.7), 2)),
        wing_flare_deg=0.0 if rng.random() < 0.5 else float(np.round(rng.uniform(10, 35), 1)),
        approach_length=float(np.round(rng.uniform(3.0, 6.0), 1)),
    )
    low = depth + head + abutment.ground_drop + 3.0
    geometry_args["height"] = float(np.round(rng.uniform(low, low + 10.0), 1))
    geometry = Geometry(**geometry_args)
    if math.isfinite(geometry.radius) and abs(geometry.radius) < 3 * (deck.width + abutment.wing_length):
        geometry = replace(geometry, radius=math.copysign(3.5 * (deck.width + abutment.wing_length), geometry.radius))
    pick = rng.random()
    if pick < 0.5:
        barrier = Railing(post_spacing=float(rng.choice([2.0, 2.5, 3.0])), rails=int(rng.integers(1, 4)))
    elif pick < 0.8:
        barrier = Parapet(height=float(np.round(rng.uniform(0.8, 1.1), 2)))
    else:
        barrier = Guardrail(post_spacing=float(rng.choice([1.33, 2.0, 4.0])))
    return FamilyParams(name=f"random-{seed}", geometry=geometry, deck=deck, pier=pier, abutment=abutment,
                        barrier=barrier, origin_e=2_600_000.0 + float(np.round(rng.uniform(-5000, 5000))),
                        origin_n=1_200_000.0 + float(np.round(rng.uniform(-5000, 5000))))
