"""Parameters of a synthetic box-girder road bridge, presets and ``key=value`` overrides."""

from __future__ import annotations

import math
from dataclasses import dataclass

from bridgetwin.core.config import override_config, parse_assignments
from bridgetwin.core.errors import ParameterError

PIER_SHAPES = ("rectangular", "circular")


@dataclass(frozen=True)
class BridgeParams:
    """A reinforced-concrete box-girder road bridge over a valley. Metres and degrees.

    Placement and alignment (the axis is the deck top centreline = top of the girder):

    name : preset or bridge name, used in file metadata
    crs : CRS of all coordinates, e.g. "EPSG:2056" (Swiss LV95)
    origin_e, origin_n : plan position of the axis start (girder start), metres, CRS
    heading_deg : direction of travel at the start, degrees counter-clockwise from east
    radius : plan radius of the axis, metres; ``inf`` = straight; > 0 curves left,
        < 0 curves right
    spans : number of spans (piers = spans - 1)
    span_length : distance between support axes (bearing lines), metres
    slope_percent : longitudinal slope of the axis, percent (rise per 100 m of station)
    height : deck top above the valley floor at mid-length, metres
    valley_elevation : elevation of the valley floor at mid-length, metres

    Cross-section (box girder with cantilever slabs and one hollow cell):

    deck_width : total width of the top slab, metres
    girder_depth : from the deck top to the girder bottom, metres
    bottom_width : width of the bottom slab, metres
    web_flare : horizontal outward lean of each web from bottom to top, metres
    web_thickness : horizontal thickness of each web, metres
    top_slab_thickness, bottom_slab_thickness : slab thicknesses inside the cell, metres
    cantilever_root_thickness, cantilever_tip_thickness : cantilever slab depth at the web
        and at the deck edge, metres
    haunch : chamfer of the cell's upper corners, metres

    Deck equipment:

    pavement_thickness : asphalt layer on the girder top between the guardrails, metres
    guardrail_width : width of the guardrail kerb on each deck edge, metres
    guardrail_height : height of the guardrail above the girder top, metres
    kerb_height : height of the kerb part of the guardrail, metres
    parapet_thickness : thickness of the upright part of the guardrail, metres
    divider_height, divider_base_width : New-Jersey road divider on the pavement, metres
    drain_pipe_diameter : outer diameter of the two longitudinal drain pipes, metres
    drain_pipe_offset : |offset| of the pipe centres under the cantilevers, metres
    drain_pipe_gap : clearance between pipe and cantilever soffit, metres

    Supports:

    pier_shape : "rectangular" or "circular"
    pier_width : across the axis (rectangular) or diameter (circular), metres
    pier_thickness : along the axis (rectangular piers), metres
    pier_skew_deg : rotation of the piers about the vertical against the axis normal, degrees
    pier_head_height : height of the rectangular head on circular piers that carries the
        bearings under the webs (plan: pier_width along the axis, bearings' reach across);
        0 = no head, the bearings then stand closer together on the column
    pier_embedment : depth of pier and abutment bottoms below the lowest ground, metres
    bearing_size : plan edge of the square bearings, metres
    bearing_height : height of the bearings (pier top to girder bottom), metres
    bearing_end_distance : girder end to the abutment bearing axis, metres
    abutment_gap : girder end to the abutment back wall, metres
    abutment_back_thickness : thickness of the back wall, metres
    abutment_seat_front : reach of the seat in front of the girder end, metres
    abutment_ground_drop : ground below the seat top in front of the abutments, metres

    Terrain and meshing:

    terrain_margin : how far the ground surface reaches beyond the bridge, metres
    terrain_step : grid step of the ground surface, metres
    terrain_roughness : amplitude of random ground undulation, metres
    mesh_step : station step of meshes swept along the axis, metres
    circle_segments : polygon segments of circular profiles
    """

    name: str = "demo"
    crs: str = "EPSG:2056"
    origin_e: float = 2_600_000.0
    origin_n: float = 1_200_000.0
    heading_deg: float = 30.0
    radius: float = 900.0
    spans: int = 3
    span_length: float = 40.0
    slope_percent: float = 1.5
    height: float = 15.0
    valley_elevation: float = 450.0

    deck_width: float = 13.0
    girder_depth: float = 2.8
    bottom_width: float = 6.0
    web_flare: float = 0.5
    web_thickness: float = 0.45
    top_slab_thickness: float = 0.30
    bottom_slab_thickness: float = 0.25
    cantilever_root_thickness: float = 0.45
    cantilever_tip_thickness: float = 0.25
    haunch: float = 0.30

    pavement_thickness: float = 0.08
    guardrail_width: float = 0.6
    guardrail_height: float = 1.0
    kerb_height: float = 0.25
    parapet_thickness: float = 0.2
    divider_height: float = 0.81
    divider_base_width: float = 0.6
    drain_pipe_diameter: float = 0.2
    drain_pipe_offset: float = 5.0
    drain_pipe_gap: float = 0.03

    pier_shape: str = "rectangular"
    pier_width: float = 6.2
    pier_thickness: float = 1.6
    pier_skew_deg: float = 0.0
    pier_head_height: float = 1.5
    pier_embedment: float = 1.0
    bearing_size: float = 0.8
    bearing_height: float = 0.3
    bearing_end_distance: float = 0.7
    abutment_gap: float = 0.1
    abutment_back_thickness: float = 1.0
    abutment_seat_front: float = 1.5
    abutment_ground_drop: float = 1.5

    terrain_margin: float = 30.0
    terrain_step: float = 2.0
    terrain_roughness: float = 0.3
    mesh_step: float = 2.0
    circle_segments: int = 32

    def __post_init__(self) -> None:
        validate(self)

    @property
    def length(self) -> float:
        """Girder length, metres: the spans plus the bearing distance at both ends."""
        return self.spans * self.span_length + 2.0 * self.bearing_end_distance


def _fail(field_name: str, message: str) -> None:
    raise ParameterError(f"bridge parameter '{field_name}': {message}")


def validate(p: BridgeParams) -> None:
    """Raise :class:`ParameterError` naming the first field that cannot work."""
    positive = [
        "span_length", "height", "deck_width", "girder_depth", "bottom_width", "web_thickness",
        "top_slab_thickness", "bottom_slab_thickness", "cantilever_root_thickness",
        "cantilever_tip_thickness", "pavement_thickness", "guardrail_width", "guardrail_height",
        "kerb_height", "parapet_thickness", "divider_height", "divider_base_width",
        "drain_pipe_diameter", "drain_pipe_gap", "pier_width", "pier_thickness",
        "pier_embedment", "bearing_size", "bearing_height", "bearing_end_distance",
        "abutment_gap", "abutment_back_thickness", "abutment_seat_front",
        "abutment_ground_drop", "terrain_margin", "terrain_step", "mesh_step",
    ]
    for name in positive:
        value = getattr(p, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            _fail(name, f"must be a finite number > 0, got {value!r}")
    for name in ("origin_e", "origin_n", "heading_deg", "slope_percent", "valley_elevation",
                 "pier_skew_deg", "web_flare", "haunch", "terrain_roughness"):
        if not math.isfinite(getattr(p, name)):
            _fail(name, f"must be finite, got {getattr(p, name)!r}")
    if math.isnan(p.radius) or p.radius == 0:
        _fail("radius", "must be non-zero (inf for a straight bridge)")
    if math.isfinite(p.radius) and abs(p.radius) < 3.0 * (p.deck_width + p.terrain_margin):
        _fail("radius", f"|radius| {abs(p.radius)} m is too tight for the deck and terrain; use >= "
              f"{3.0 * (p.deck_width + p.terrain_margin):.0f} m or inf")
    if not isinstance(p.spans, int) or p.spans < 1:
        _fail("spans", f"must be an integer >= 1, got {p.spans!r}")
    if not isinstance(p.circle_segments, int) or p.circle_segments < 8:
        _fail("circle_segments", f"must be an integer >= 8, got {p.circle_segments!r}")
    if p.pier_shape not in PIER_SHAPES:
        _fail("pier_shape", f"must be one of {', '.join(PIER_SHAPES)}, got {p.pier_shape!r}")
    if not (math.isfinite(p.pier_head_height) and p.pier_head_height >= 0):
        _fail("pier_head_height", f"must be >= 0 metres, got {p.pier_head_height!r}")
    if abs(p.pier_skew_deg) > 45:
        _fail("pier_skew_deg", f"must be within +-45 degrees, got {p.pier_skew_deg}")
    if abs(p.slope_percent) > 10:
        _fail("slope_percent", f"must be within +-10 %, got {p.slope_percent}")
    web_top = p.bottom_width / 2 + p.web_flare
    if not 0 < web_top < p.deck_width / 2 - 0.5:
        _fail("web_flare", "the webs must meet the top slab at least 0.5 m inside the deck edge")
    if p.cantilever_tip_thickness > p.cantilever_root_thickness:
        _fail("cantilever_tip_thickness", "must not exceed cantilever_root_thickness")
    if p.cantilever_root_thickness >= p.girder_depth - p.bottom_slab_thickness - 0.5:
        _fail("cantilever_root_thickness", "leaves no room for the webs; reduce it or deepen the girder")
    cell_height = p.girder_depth - p.top_slab_thickness - p.bottom_slab_thickness
    if cell_height < 0.5 + p.haunch:
        _fail("girder_depth", "the cell would be lower than 0.5 m plus the haunch; deepen the girder")
    if p.bottom_width / 2 - p.web_thickness < 0.5 + p.haunch:
        _fail("web_thickness", "the cell would be narrower than 1 m; thin the webs or widen the bottom")
    if 2 * p.guardrail_width + p.divider_base_width >= p.deck_width - 2.0:
        _fail("guardrail_width", "guardrails and divider leave no road on the deck")
    if p.parapet_thickness >= p.guardrail_width:
        _fail("parapet_thickness", "must be less than guardrail_width")
    if p.kerb_height >= p.guardrail_height or p.kerb_height <= p.pavement_thickness:
        _fail("kerb_height", "must lie between pavement_thickness and guardrail_height")
    r = p.drain_pipe_diameter / 2
    if not web_top + r + 0.05 < p.drain_pipe_offset < p.deck_width / 2 - r - 0.05:
        _fail("drain_pipe_offset", f"the pipes must hang under the cantilevers, between "
              f"{web_top + r + 0.05:.2f} and {p.deck_width / 2 - r - 0.05:.2f} m from the axis")
    if p.bearing_size / 2 + 0.05 > p.bearing_end_distance:
        _fail("bearing_end_distance", "must exceed half the bearing size plus 5 cm")
    if p.abutment_seat_front < p.bearing_end_distance + p.bearing_size / 2 + 0.1:
        _fail("abutment_seat_front", "the seat must reach 10 cm beyond the abutment bearings")
    if p.pier_shape == "rectangular" and p.pier_thickness < p.bearing_size + 0.1:
        _fail("pier_thickness", "the bearings need a pier at least bearing_size + 0.1 m thick")
    skew = math.radians(abs(p.pier_skew_deg))
    reach = p.bearing_size / 2 * (math.cos(skew) + math.sin(skew))
    if p.bottom_width / 2 < 2 * reach + 0.1:
        _fail("bearing_size", "two bearings do not fit under the girder soffit; use smaller bearings")
    need = p.bearing_size * (1 + math.sqrt(2)) + 0.2 if p.pier_shape == "circular" else 2 * p.bearing_size + 0.3
    if p.pier_width < need:
        _fail("pier_width", f"two bearings need a {p.pier_shape} pier at least {need:.2f} m wide")
    if p.span_length < 2 * p.pier_thickness + 2 * p.bearing_size:
        _fail("span_length", "is too short for the piers")
    if p.height < p.girder_depth + p.bearing_height + p.abutment_ground_drop + 2.0:
        _fail("height", "the piers would be shorter than 2 m; raise the deck or reduce the drop")
    if p.terrain_roughness < 0 or p.terrain_roughness > p.abutment_ground_drop / 3:
        _fail("terrain_roughness", f"must be between 0 and abutment_ground_drop / 3 "
              f"({p.abutment_ground_drop / 3:.2f} m)")
    if p.bearing_height <= abs(p.slope_percent) / 100 * (p.pier_thickness + p.pier_width) + 0.02:
        _fail("bearing_height", "the pier top would touch the sloped girder; raise the bearings")


#: Bridges to start from. ``curved-350`` has the size of the paper's first case study
#: (350 m long, 15 m wide, 40 m high, curved); ``skewed`` is ``demo`` with skewed piers.
PRESETS: dict[str, BridgeParams] = {
    "demo": BridgeParams(),
    "curved-350": BridgeParams(
        name="curved-350",
        radius=600.0,
        spans=7,
        span_length=50.0,
        slope_percent=2.0,
        height=40.0,
        deck_width=15.0,
        bottom_width=7.0,
        girder_depth=3.0,
        drain_pipe_offset=5.5,
        pier_shape="circular",
        pier_width=4.0,
        heading_deg=75.0,
        origin_e=2_601_200.0,
        origin_n=1_199_400.0,
    ),
    "skewed": BridgeParams(name="skewed", pier_skew_deg=12.0),
}


#: The name that draws a bridge from the whole family (with the seed).
RANDOM = "random"


def preset_names() -> list[str]:
    """Every preset name: the box-girder presets, the family types and ``random``."""
    from bridgetwin.synth.family import FAMILY_PRESETS

    return [*PRESETS, *FAMILY_PRESETS, RANDOM]


def preset(name: str, seed: int = 0):
    """The preset ``name`` (a :class:`BridgeParams` or a family type's
    :class:`~bridgetwin.synth.family.FamilyParams`); ``random`` draws one from the family
    with ``seed``. :class:`ParameterError` listing the presets if unknown."""
    from bridgetwin.synth.family import FAMILY_PRESETS, random_params

    if name in PRESETS:
        return PRESETS[name]
    if name in FAMILY_PRESETS:
        return FAMILY_PRESETS[name]
    if name == RANDOM:
        return random_params(seed)
    raise ParameterError(f"unknown bridge preset '{name}'; choose one of {', '.join(preset_names())}")


def apply_overrides(params, overrides: list[str] | dict[str, str]):
    """``params`` with ``key=value`` overrides (strings parsed by the field types).

    overrides : ["radius=500", "spans=5"] or {"radius": "500"}; family bridges take
    ``part.field=value`` ("deck.girders=5"). An unknown key raises
    :class:`ParameterError` naming it.
    """
    from bridgetwin.synth.family import FamilyParams, apply_family_overrides

    if isinstance(params, FamilyParams):
        return apply_family_overrides(params, overrides)
    table = overrides if isinstance(overrides, dict) else parse_assignments(list(overrides), "--set")
    return override_config(params, table, "bridge parameter")
