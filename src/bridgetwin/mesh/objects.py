"""The mesh stage: one closed mesh per labeled element instance.

Each instance is meshed on its own; an instance that cannot be meshed (fewer than 4
points, all on a plane, NaN coordinates, parameters that leave no cell) gets a
:class:`MeshResult` with its reason and the other instances go on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import BridgetwinError, InputFileError, MeshError, ParameterError
from bridgetwin.core.classes import DEFAULT_CLASSES, UNLABELED
from bridgetwin.core.names import check_name
from bridgetwin.core.types import ElementMesh, PointCloud, Template
from bridgetwin.mesh.across import across_sweep
from bridgetwin.mesh.baselines import alpha_shape_mesh, ball_pivoting_mesh, poisson_mesh
from bridgetwin.mesh.complete import check_reach, clip_to_points, register_anchor, surface_shares
from bridgetwin.mesh.design import design_solid
from bridgetwin.mesh.ends import end_lines, trim_ends
from bridgetwin.mesh.circle import (
    circle_profile,
    fit_circle,
    mask_is_disk,
    template_disk,
)
from bridgetwin.mesh.config import (
    ACROSS_CLASSES,
    AXIS_CLASSES,
    GROUND_CUT_CLASSES,
    METHODS,
    POINT_PROFILE_CLASSES,
    POSTED_CLASSES,
    SWEEP_CLASSES,
    TERRAIN_CLASSES,
    MeshConfig,
)
from bridgetwin.mesh.fit import fit_profiles_to_points
from bridgetwin.mesh.frames import element_frame
from bridgetwin.mesh.geometry import convex_hull_mesh, is_watertight
from bridgetwin.mesh.partition import check_instance_points, partition_mesh
from bridgetwin.mesh.posts import posted_mesh, rails_between, split_posts
from bridgetwin.mesh.profile import (
    Profile,
    fit_template_profiles,
    profiles_from_points,
    sweep_mesh,
    sweep_stations,
)
from bridgetwin.mesh.simplify import simplify_mesh
from bridgetwin.mesh.terrain import cut_at_ground
from bridgetwin.model.ontology import class_kinds

#: Small elements seen by few points (bearings): placed as their design solid
#: (:mod:`bridgetwin.mesh.design`) when a template of them is known.
SMALL_CLASSES: frozenset[str] = class_kinds().small

#: Labeled classes that are not bridge elements and are never meshed.
NOT_ELEMENTS: frozenset[str] = frozenset({DEFAULT_CLASSES[UNLABELED]}) | class_kinds().not_structural

#: pixel (metres) of the section images that follow an element of points alone along
#: the axis (:func:`_drift`), how far (metres) a piece of it is searched off the rest, and
#: the largest such image (10 m by 10 m)
_DRIFT_PIXEL = 0.01
_DRIFT_REACH = 0.15
_DRIFT_MAX_PIXELS = 1_000_000


@dataclass(frozen=True, eq=False)
class SweepHint:
    """What segmentation found for a prismatic element.

    template : the matched cross-section template (its mask is the profile), or None
    stations : (S,) float64, metres, the stations where it matched, or None
    anchor : (t, h) of the template's top-left corner where it matched; None = design anchor
    elevation : for a small element (a bearing), its longitudinal template (the side
        view gives the length along the axis), or None
    source : how the template was chosen: "segment" (named in the segment's
        ``instances.json``) or "nearest offset" (the one whose mask lies nearest the
        instance's median offset)
    """

    template: Template | None = None
    stations: np.ndarray | None = None
    anchor: tuple[float, float] | None = None
    source: str = ""
    elevation: Template | None = None


@dataclass(frozen=True, eq=False)
class MeshResult:
    """The outcome for one instance.

    mesh : the closed mesh, or None when the instance failed (``error`` says why)
    method : the method used ("partition", "sweep", "design" (a small element placed as
        its design solid), "alpha", "bpa", "poisson")
    points : points of the instance; seconds : wall time of its meshing
    params : the parameters used (partition cells and overlap, sweep profile, ...);
        ``completion`` (template, status "design" | "points only" | "refused", reason)
        and ``surface`` (shares of the surface from points, design, closed hull)
    warnings : one line each, for a completion refused or a template that could not
        complete the element (it was meshed from its points alone)
    """

    class_name: str
    instance: int
    method: str
    mesh: ElementMesh | None
    points: int
    seconds: float
    params: dict = field(default_factory=dict)
    error: str | None = None
    warnings: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.class_name}_{self.instance}"

    @property
    def ok(self) -> bool:
        return self.mesh is not None


def resolve_method(method: str, class_name: str, axis: AxisFrame | None) -> str:
    """The concrete method: with a known axis, ``auto`` sweeps prismatic classes along it
    (SWEEP_CLASSES) and prisms across the bridge across it (ACROSS_CLASSES); it
    partitions the other classes, and every class when the axis is unknown.

    >>> resolve_method("auto", "pier", None)  # no axis: every class is partitioned
    'partition'
    """
    if method not in METHODS:
        raise ParameterError(f"mesh: unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if method != "auto":
        return method
    sweeps = class_name in SWEEP_CLASSES or class_name in ACROSS_CLASSES
    return "sweep" if sweeps and axis is not None else "partition"


def _circle_profiles(sth: np.ndarray, template: Template, anchor, config: MeshConfig):
    """A round element: a circle fitted to its points near the template's disk.
    sth : (N, 3) float64 station, offset, height, metres. Returns (profiles or None,
    (N,) bool inliers or None, description of the profile's source)."""
    centre, radius = template_disk(template, anchor)
    try:
        try:
            circle = fit_circle(sth[:, 1:], centre, radius, config)
        except MeshError:  # the template is that of another pipe (the other side)
            circle = fit_circle(sth[:, 1:], np.median(sth[:, 1:], axis=0), radius, config)
    except MeshError as error:
        return None, None, f"points (no circle near template {template.name}: {error})"
    source = (
        f"circle fitted to {int(circle.inliers.sum())} points near template {template.name} "
        f"(radius {circle.radius:.3f} m, rms {circle.rms:.4f} m)"
    )
    radius = circle.radius
    if template.section is not None:  # the exact section: its radius, unless the points show another
        import shapely

        design = float(np.sqrt(sum(shapely.Polygon(rings[0], rings[1:]).area for rings in template.section) / np.pi))
        if abs(radius - design) <= config.circle.design_radius_share * design:
            radius = design
            source += f"; the design's radius {design:.3f} m"
    return [circle_profile(circle.centre, radius, config.circle.circle_vertices)], circle.inliers, source


def _circle_moves(sth: np.ndarray, circle: Profile, station_range: tuple[float, float], config: MeshConfig):
    """For a round element longer than 1.5 ``completion_piece``: the move (t, h) of its
    circle's centre along the axis, a function of the station (S,) -> (S, 2): the centres
    of circles fitted to the points (N, 3) of each piece about ``completion_piece`` long
    (interpolated between the pieces' middles; a piece whose circle does not fit stays
    put; the radius stays the whole pipe's); None for a shorter one, or when no piece
    moves. The estimated axis wanders a few centimetres off the pipe."""
    lo, hi = station_range
    if hi - lo <= 1.5 * config.design.completion_piece:
        return None
    centre = circle.outer.mean(axis=0)
    radius = float(np.mean(np.linalg.norm(circle.outer - centre, axis=1)))
    edges, piece_of = _pieces(sth[:, 0], lo, hi, config.design.completion_piece)
    count = len(edges) - 1
    moves = np.zeros((count, 2))
    for k in range(count):
        try:
            fit = fit_circle(sth[piece_of == k, 1:], centre, radius, config)
        except MeshError:
            continue
        if np.hypot(*(fit.centre - centre)) > config.design.completion_resolution:
            moves[k] = fit.centre - centre
    if not moves.any():
        return None
    return _moves_along(edges, moves)


def _pieces(s: np.ndarray, lo: float, hi: float, piece: float) -> tuple[np.ndarray, np.ndarray]:
    """Pieces of about ``piece`` metres from station ``lo`` to ``hi``: their (K + 1,)
    edges, and the piece (N,) of each station ``s`` (clipped to the first and last)."""
    count = int(np.ceil((hi - lo) / piece))
    edges = np.linspace(lo, hi, count + 1)
    return edges, np.clip(np.searchsorted(edges, s) - 1, 0, count - 1)


def _moves_along(edges: np.ndarray, moves: np.ndarray):
    """The (t, h) move at any stations (S,) -> (S, 2), interpolated between the moves
    (K, 2) of the pieces between ``edges`` (K + 1,), taken at their middles."""
    middles = 0.5 * (edges[:-1] + edges[1:])
    return lambda s: np.column_stack([np.interp(s, middles, moves[:, 0]), np.interp(s, middles, moves[:, 1])])


def _drift(sth: np.ndarray, lo: float, hi: float, config: MeshConfig):
    """How an element of points alone (no template to register) wanders off the axis
    between stations ``lo`` and ``hi``: per piece of about ``posts_drift_piece`` metres,
    the (t, h) shift that lays the section image of its points ``sth`` (N, 3) (a
    railing's rails between its posts) best onto that of all of them (twice, the second
    time onto all of them moved back by the first), interpolated along the axis
    (:func:`_moves_along`); None when it is too short for two pieces. An estimated axis
    wanders a few centimetres in plan: a railing's section taken from all its points in
    the axis frame grew by that (beam-slab's rails by 80 % in volume). Images, not
    medians: which of two rails a piece's scan saw more of moved its median by their
    distance."""
    edges, piece_of = _pieces(sth[:, 0], lo, hi, config.sweep.posts_drift_piece)
    if len(edges) < 3:
        return None
    px, reach = _DRIFT_PIXEL, int(round(_DRIFT_REACH / _DRIFT_PIXEL))
    origin = sth[:, 1:].min(axis=0) - (reach + 2) * px
    shape = tuple(int(v) for v in np.ceil((sth[:, 1:].max(axis=0) - origin) / px) + reach + 3)
    if shape[0] * shape[1] > _DRIFT_MAX_PIXELS:
        return None  # no rail section: a section metres across is something else

    def image(th: np.ndarray) -> np.ndarray:
        cells = np.floor((th - origin) / px).astype(np.int64)
        inside = (cells >= 0).all(axis=1) & (cells[:, 0] < shape[0]) & (cells[:, 1] < shape[1])
        out = np.zeros(shape, dtype=np.float32)
        out[cells[inside, 0], cells[inside, 1]] = 1.0
        return cv2.GaussianBlur(out, (0, 0), 1.0)

    moves = np.zeros((len(edges) - 1, 2))
    for _ in range(2):
        move_at = _moves_along(edges, moves)
        whole = image(sth[:, 1:] - move_at(sth[:, 0]))
        for k in range(len(edges) - 1):
            piece = sth[piece_of == k]
            if len(piece) < config.fit.fit_min_points:
                continue  # too few points to tell: it keeps the move it had
            inner = image(piece[:, 1:])[reach:-reach, reach:-reach]
            scores = cv2.matchTemplate(whole, inner, cv2.TM_CCORR_NORMED)
            best = np.unravel_index(int(np.argmax(scores)), scores.shape)
            moves[k] = (reach - np.asarray(best)) * px
    return _moves_along(edges, moves)


def _template_profiles(sth: np.ndarray, template: Template, anchor, config: MeshConfig, name: str):
    """The template's design section registered onto the points (``complete_from_design``),
    its outline moved inward to fit them, then (``fit_profile``) its seen edges fitted to
    them; the unseen ones keep the design's place. Returns (profiles or None, description
    of the profile's source, the ``completion`` record). None means the template cannot
    complete this element (no outline, the points lie away from it, or it reaches beyond
    them by more than ``completion_reach``): the record says why."""
    record = {"template": template.name, "status": "design"}
    try:
        shrinks = config.sweep.template_shrinks
        if config.design.complete_from_design:
            anchor, shift, _, thin, _ = register_anchor(template, sth[:, 1:], anchor, config)
            # a part thinner than the grown pixels (a pavement layer under a 0.1 m pixel)
            # keeps the one pixel registering it left: no fit can tell its thickness
            shrinks = (thin,) if thin < config.design.completion_shrink else shrinks
            record["shift"] = round(shift, 4)
        fitted, shrink, misfit = fit_template_profiles(template, sth, config.sweep.profile_epsilon, shrinks, anchor)
    except (MeshError, ParameterError) as error:
        record.update(status="points only", reason=str(error))
        return None, f"points (template {template.name} gives no section: {error})", record
    if misfit > config.sweep.template_misfit:  # the points are not where the template is (a stray fragment)
        reason = f"template {template.name} lies {misfit:.2f} m from them on average"
        record.update(status="points only", reason=reason)
        return None, f"points ({reason})", record
    inside = _share_inside(fitted, sth, config)
    design_area = float(sum(p.area for p in fitted))
    if inside > config.design.completion_inside_share and _spans_section(fitted, sth, config) and \
            design_area > config.design.completion_inside_area * float(sum(p.area for p in profiles_from_points(sth, config))):
        # the scanner saw through the design section (a steel web 2 cm thick drawn two
        # 0.1 m pixels wide): the points, not the drawing, show the section. Points inside
        # a coarse drawing's sloped faces alone do not refuse it: their own section, rows
        # filled between the outermost points, is then about as large
        reason = (f"{inside:.0%} of the points lie more than {config.design.completion_inside} m inside "
                  f"template {template.name}'s section, {config.design.completion_inside_area} times as large "
                  "as theirs")
        record.update(status="points only", reason=reason)
        return None, f"points ({reason})", record
    source = f"template {template.name} (outline moved {shrink} px inward to fit the points)"
    if config.fit.fit_profile:
        fitted, report = fit_profiles_to_points(fitted, sth[:, 1:], template.pixel_size, config,
                                                exact=template.section is not None)
        source += f"; {report.describe()}"
    if config.design.complete_from_design:
        try:
            record["reach"] = round(check_reach(fitted, sth[:, 1:], config, name), 4)
        except MeshError as error:
            record.update(status="refused", reason=str(error))
            return None, f"points (completion from template {template.name} refused)", record
        fitted, cut = clip_to_points(fitted, sth[:, 1:], config)
        if cut:
            record["cut_to_points"] = cut
    return fitted, source, record


def _spans_section(profiles: list[Profile], sth: np.ndarray, config: MeshConfig) -> bool:
    """True when the points ``sth`` (N, 3) span at least ``completion_seen_share`` of the
    section's extent in t and in h: the element was seen around, so its own section can
    stand for the drawing (a slab seen only from above spans its width, not its depth)."""
    every = np.concatenate([p.outer for p in profiles])
    extent = every.max(axis=0) - every.min(axis=0)
    low, high = np.quantile(sth[:, 1:], [0.005, 0.995], axis=0)
    return bool(np.all(high - low >= config.design.completion_seen_share * extent))


def _share_inside(profiles: list[Profile], sth: np.ndarray, config: MeshConfig) -> float:
    """Share of the points ``sth`` (N, 3), metres, lying inside the section ``profiles``
    more than ``completion_inside`` from its outline (points are on faces, not within):
    the median over ``sweep_station_step`` long stretches along the axis, so the end
    faces of an element (inside its section's outline, seen at its two ends) do not count."""
    import shapely

    pick = sth if len(sth) <= 4 * config.design.completion_sample else \
        sth[np.random.default_rng(0).choice(len(sth), 4 * config.design.completion_sample, replace=False)]
    if not len(pick):
        return 0.0
    section = shapely.union_all([shapely.Polygon(p.outer, list(p.holes)).buffer(0) for p in profiles])
    points = shapely.points(pick[:, 1:])
    deep = shapely.contains(section, points) & (shapely.distance(section.boundary, points) > config.design.completion_inside)
    stretch = np.floor((pick[:, 0] - pick[:, 0].min()) / config.sweep.sweep_station_step).astype(np.int64)
    counts = np.bincount(stretch)
    shares = np.bincount(stretch, weights=deep.astype(np.float64))[counts > 0] / counts[counts > 0]
    return float(np.median(shares))


def _sweep(xyz, class_name, instance, axis, hint: SweepHint | None, config: MeshConfig):
    """The element swept along the axis, cut at its skewed ends (:mod:`bridgetwin.mesh.ends`)."""
    if axis is None:
        raise MeshError(f"{class_name}_{instance}: the sweep needs the bridge axis; pass it (--axis)")
    check_instance_points(xyz, f"{class_name}_{instance}")
    if len(xyz) > config.sweep.sweep_sample:
        xyz = xyz[np.random.default_rng(0).choice(len(xyz), config.sweep.sweep_sample, replace=False)]
    sth = axis.to_sth(xyz)
    mesh, params = _sweep_square(sth, class_name, instance, axis, hint, config)
    lines = end_lines(sth, config) if config.sweep.trim_skewed_ends else []
    if lines:
        trimmed = trim_ends(mesh, axis, lines)
        if is_watertight(trimmed):
            mesh = trimmed
            params["skewed_ends"] = [{"side": "start" if e.side < 0 else "end", "station": round(e.a, 3),
                                      "per_offset": round(e.b, 5)} for e in lines]
    return mesh, params


def _sweep_square(sth, class_name, instance, axis, hint: SweepHint | None, config: MeshConfig):
    """The element's section swept along the axis between its first and last stations.
    sth : (N, 3) float64 station, offset, height of its points, metres."""
    lo, hi = np.quantile(sth[:, 0], [0.0, 1.0])
    profiles, source, completion = None, "points", None
    template = None if hint is None else hint.template
    split = split_posts(sth, config) if class_name in POSTED_CLASSES else None
    if split is not None:  # rails on posts: a swept section would be a wall as high as the posts
        drift = _drift(rails_between(sth, split, config), lo, hi, config)
        straight = sth if drift is None else sth - np.column_stack([np.zeros(len(sth)), drift(sth[:, 0])])
        # the posts found once more on the points moved back by how the rails wander
        split = split_posts(straight, config) or split
        mesh, params = posted_mesh(straight, axis, split, config, class_name, instance, drift)
        if template is not None:
            params["template"] = {"name": template.name, "from": hint.source}
        params["completion"] = {"template": None, "status": "points only",
                                "shape": f"{params['rails']} rails and {params['posts']} posts from the points"}
        return mesh, params
    shifts = None
    if template is not None and mask_is_disk(template.mask, config):
        profiles, inliers, source = _circle_profiles(sth, template, hint.anchor, config)
        if inliers is not None:
            lo, hi = np.quantile(sth[inliers, 0], [0.0, 1.0])
            # the design says it is round: the unseen back is the fitted circle's
            completion = {"template": template.name, "status": "design", "shape": "circle fitted to the points"}
            shifts = _circle_moves(sth, profiles[0], (lo, hi), config)  # the inliers of one circle miss where it wanders
        else:
            completion = {"template": template.name, "status": "points only", "reason": source}
    elif template is not None and class_name not in POINT_PROFILE_CLASSES:
        stations = sweep_stations((lo, hi), config.sweep.sweep_station_step, hint.stations)
        if config.design.complete_from_design and stations[-1] - stations[0] > 1.5 * config.design.completion_piece:
            mesh, params = _sweep_in_pieces(sth, template, hint, axis, stations, config, class_name, instance)
            if mesh is not None:
                return mesh, params
            profiles, source, completion = params
        else:
            profiles, source, completion = _template_profiles(sth, template, hint.anchor, config,
                                                              f"{class_name}_{instance}")
    if profiles is None:
        profiles = profiles_from_points(sth, config)
    stations = sweep_stations((lo, hi), config.sweep.sweep_station_step, None if hint is None else hint.stations)
    mesh = sweep_mesh(profiles, axis, stations, class_name, instance, None if shifts is None else shifts(stations))
    if shifts is not None:
        source += f"; its centre refitted every {config.design.completion_piece:g} m"
    params = {
        "profile": source,
        **({} if template is None else {"template": {"name": template.name, "from": hint.source}}),
        "profile_area": float(sum(p.area for p in profiles)),
        "voids": int(sum(len(p.holes) for p in profiles)),
        "stations": [float(stations[0]), float(stations[-1])],
    }
    if completion is not None:
        params["completion"] = completion
    return mesh, params


def _sweep_in_pieces(sth, template: Template, hint: SweepHint, axis, stations: np.ndarray, config: MeshConfig,
                     class_name: str, instance: int):
    """A long element registered in pieces of about ``completion_piece`` metres.

    An estimated axis wanders a few centimetres off the design axis, in plan and in
    height (tens of centimetres where a long stretch of deck top was not scanned), so one
    shift of the design section does not fit the whole element: it is registered onto the
    whole element, then onto each piece's points in turn, searched from the place of the
    piece before it (a piece moves off that only where that fits its points better by
    ``completion_piece_gain``). The moves, taken at
    the pieces' middles, are interpolated along the axis; the points are moved back by
    theirs (so all pieces line up), the section is fitted once to all of them, and swept
    moved by the move at each station: one closed solid that follows the element.
    Returns the mesh and its parameters, or None and what :func:`_template_profiles`
    gives for the whole element when no piece moves."""
    name = f"{class_name}_{instance}"
    edges, piece_of = _pieces(sth[:, 0], stations[0], stations[-1], config.design.completion_piece)
    count = len(edges) - 1
    try:
        whole = register_anchor(template, sth[:, 1:], hint.anchor, config)
        moves = np.zeros((count, 2))
        # each piece is searched from where the one before it fits: an estimated axis
        # drifts smoothly, over a long stretch farther off than one search reaches
        start = whole.anchor
        for k in range(count):
            sub = sth[piece_of == k, 1:]
            if len(sub) >= config.fit.fit_min_points:  # too few points to move it: it stays with the one before
                piece = register_anchor(template, sub, start, config, sample=config.design.completion_piece_sample)
                # a piece moves only where that fits its points clearly better: a piece
                # seen on one face alone fits many places about as well
                if piece.shift > config.design.completion_resolution and \
                        piece.score < (1 - config.design.completion_piece_gain) * piece.unmoved:
                    start = piece.anchor
            moves[k] = np.subtract(start, whole.anchor)
    except MeshError:
        moves = None
    if moves is None or not moves.any():
        profiles, source, completion = _template_profiles(sth, template, hint.anchor, config, name)
        return None, (profiles, source, completion)
    move_at = _moves_along(edges, moves)
    reference = np.asarray(whole.anchor)
    straight = sth.copy()
    straight[:, 1:] -= move_at(sth[:, 0])
    profiles, source, completion = _template_profiles(straight, template, (float(reference[0]), float(reference[1])),
                                                      config, name)
    if profiles is None:
        return None, (None, source, completion)
    completion["pieces"] = [{"stations": [round(float(a), 2), round(float(b), 2)],
                             "move": [round(float(v), 3) for v in move]}
                            for a, b, move in zip(edges[:-1], edges[1:], moves)]
    mesh = sweep_mesh(profiles, axis, stations, class_name, instance, shifts=move_at(stations))
    params = {
        "profile": f"{source}; in {count} pieces of {edges[1] - edges[0]:.1f} m, each moved onto its points",
        "template": {"name": template.name, "from": hint.source},
        "profile_area": float(sum(p.area for p in profiles)),
        "voids": int(sum(len(p.holes) for p in profiles)),
        "stations": [float(stations[0]), float(stations[-1])],
        "completion": completion,
    }
    return mesh, params


def _across(xyz, class_name, instance, axis, config: MeshConfig):
    """An element that is a prism across the bridge: its section swept across it."""
    if axis is None:
        raise MeshError(f"{class_name}_{instance}: the sweep needs the bridge axis; pass it (--axis)")
    check_instance_points(xyz, f"{class_name}_{instance}")
    return across_sweep(xyz, class_name, instance, axis, config)


def mesh_instance(
    xyz: np.ndarray,
    class_name: str,
    instance: int,
    method: str = "auto",
    axis: AxisFrame | None = None,
    hint: SweepHint | None = None,
    config: MeshConfig = MeshConfig(),
    ground: np.ndarray | None = None,
) -> MeshResult:
    """Mesh one instance's points ``xyz`` (N, 3), metres, project CRS.

    ground : (M, 3) the cloud's terrain points; an element standing in the ground
    (GROUND_CUT_CLASSES) is cut at the ground surface they show around it

    A :class:`MeshError` or :class:`ParameterError` for this instance is caught and
    returned in the result's ``error``; an unknown ``method`` raises.

    >>> import numpy as np
    >>> xyz = np.random.default_rng(0).uniform((-1, -1, 0), (1, 1, 6), (3000, 3))
    >>> from bridgetwin.mesh.config import PartitionConfig
    >>> one_cell = MeshConfig(partition=PartitionConfig(cells=(1, 1, 1)))
    >>> result = mesh_instance(xyz, "pier", 1, method="partition", config=one_cell)
    >>> result.ok, result.method, result.points
    (True, 'partition', 3000)
    """
    chosen = resolve_method(method, class_name, axis)
    start = time.perf_counter()
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    try:
        params = {}
        design = (method == "auto" and config.design.small_from_design and class_name in SMALL_CLASSES
                  and axis is not None and hint is not None and hint.template is not None)
        if design:
            try:
                check_instance_points(xyz, f"{class_name}_{instance}")
                mesh, params = design_solid(xyz, class_name, instance, axis, hint.template, hint.elevation, config,
                                            hint.anchor)
                params["template"] = {"name": hint.template.name, "from": hint.source}
                params["completion"] = {"template": hint.template.name, "status": "design"}
                chosen = "design"
            except MeshError as error:  # meshed from the points instead, and said so
                params = {"design": f"not placed: {error}",
                          "completion": {"template": hint.template.name, "status": "refused", "reason": str(error)}}
        refused = params.get("completion")
        if chosen == "sweep" and class_name in ACROSS_CLASSES:
            mesh, params = _across(xyz, class_name, instance, axis, config)
            if mesh is None:  # the section cannot be told from the points
                chosen, params = "partition", {"across": params}
        elif chosen == "sweep":
            mesh, params = _sweep(xyz, class_name, instance, axis, hint, config)
        if chosen == "partition":
            part = xyz
            if config.partition.partition_sample and len(xyz) > config.partition.partition_sample:  # hulls need the extremes, not every point
                part = xyz[np.random.default_rng(0).choice(len(xyz), config.partition.partition_sample, replace=False)]
            frame = element_frame(part, class_name, axis, AXIS_CLASSES) if len(part) else None
            mesh, p = partition_mesh(part, frame, class_name, instance, config)
            first = p.overlap
            for grow in config.partition.pinch_overlaps:
                if is_watertight(mesh):
                    break
                spacings = grow * config.partition.overlap_spacings
                mesh, p = partition_mesh(part, frame, class_name, instance,
                                         replace(config, partition=replace(config.partition, overlap_spacings=spacings)))
                params["pinch"] = f"the union touched itself with cells overlapping {first:.3f} m; made with {p.overlap:.3f} m"
            params = {**params, "frame": frame.kind, **p.to_dict()}
        elif chosen not in ("sweep", "design"):
            check_instance_points(xyz, f"{class_name}_{instance}")
            build = {"alpha": alpha_shape_mesh, "bpa": ball_pivoting_mesh, "poisson": poisson_mesh}[chosen]
            mesh, params = build(xyz, class_name, instance, config), {}
        if chosen != "design" and refused is not None:
            params["completion"] = refused
        # a round profile is already as coarse as its circle allows: decimating it would
        # cut the section's area
        round_profile = str(params.get("profile", "")).startswith("circle")
        if config.simplify.simplify_tolerance > 0 and chosen in ("partition", "sweep") and not round_profile:
            unsimplified = mesh
            mesh = simplify_mesh(mesh, config.simplify.simplify_tolerance, "manifold", config.simplify.simplify_max_area_change)
            params["triangles_before_simplify"] = len(unsimplified.faces)
            if not is_watertight(mesh) and is_watertight(unsimplified):  # keep the closed one
                mesh, params["simplify"] = unsimplified, "not used: the simplified mesh was not closed"
        if chosen in ("partition", "sweep", "design") and not is_watertight(mesh):
            mesh = convex_hull_mesh(mesh)
            params["fallback"] = "convex hull: the union touched itself at a vertex or an edge"
        ground_warning = None
        if ground is not None and config.ground.ground_cut and class_name in GROUND_CUT_CLASSES:
            mesh, params["ground"], ground_warning = _cut_at_ground(mesh, ground, config)
        completion = params.setdefault("completion", {"template": None, "status": "points only"})
        params["surface"] = surface_shares(mesh, xyz, completion["status"] == "design", config)
    except (MeshError, ParameterError) as error:
        return MeshResult(class_name, instance, chosen, None, len(xyz), time.perf_counter() - start, {}, str(error))
    warnings = ()
    if completion["template"] is not None and completion["status"] != "design":
        warnings = (f"{class_name}_{instance}: completion from template {completion['template']} "
                    f"{'refused' if completion['status'] == 'refused' else 'not possible'}: "
                    f"{completion.get('reason', '')}; meshed from its points alone",)
    if ground_warning is not None:
        warnings += (f"{class_name}_{instance}: {ground_warning}",)
    return MeshResult(class_name, instance, chosen, mesh, len(xyz), time.perf_counter() - start, params,
                      warnings=warnings)


def _cut_at_ground(mesh: ElementMesh, ground: np.ndarray, config: MeshConfig):
    """The solid cut at the ground surface, the record of the cut for ``meshes.json``, and
    a warning when the cut was refused (else None)."""
    cut = cut_at_ground(mesh, ground, config.ground.ground_cell, config.ground.ground_margin,
                        config.ground.ground_max_removed)
    if cut is None:
        return mesh, {"status": "no ground seen around it"}, None
    record = {"status": "cut" if cut.refused is None else "refused", "removed": round(cut.removed, 4),
              "ground_seen": round(cut.seen, 3), "ground_cell": round(cut.cell, 3)}
    if cut.refused is None:
        return cut.mesh, record, None
    record["reason"] = cut.refused
    return cut.mesh, record, f"not cut at the ground surface: {cut.refused}; filled down to its lowest point"


def terrain_points(cloud: PointCloud) -> np.ndarray | None:
    """(M, 3) the points of ``cloud`` labeled as terrain (TERRAIN_CLASSES), or None.

    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> cloud = PointCloud(np.eye(3), label=np.array([1, 2, 2], np.uint8), classes={1: "pier", 2: "ground"})
    >>> terrain_points(cloud).tolist()
    [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    if cloud.label is None:
        return None
    ids = [k for k, name in cloud.classes.items() if name in TERRAIN_CLASSES]
    chosen = np.isin(cloud.label, ids)
    return cloud.xyz[chosen] if chosen.any() else None


def instances(cloud: PointCloud) -> list[tuple[str, int, np.ndarray]]:
    """(class name, instance, point indices) of every element instance in ``cloud``.

    Classes in :data:`NOT_ELEMENTS` are skipped. Points with instance 0 count as one
    instance 1 when their class has no numbered instances, and are left out otherwise.

    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> cloud = PointCloud(np.zeros((4, 3)), label=np.array([0, 3, 3, 3], np.uint8),
    ...                    instance=np.array([0, 1, 1, 2], np.int32), classes={3: "pier"})
    >>> [(name, number, index.tolist()) for name, number, index in instances(cloud)]
    [('pier', 1, [1, 2]), ('pier', 2, [3])]
    """
    if cloud.label is None:
        raise MeshError(f"{cloud.source}: the point cloud has no class labels; run `bridgetwin segment` first")
    found = []
    instance = cloud.instance if cloud.instance is not None else np.zeros(len(cloud), np.int32)
    for key in np.unique(cloud.label):
        name = cloud.classes.get(int(key), f"class_{int(key)}")
        if int(key) == 0 or name in NOT_ELEMENTS:
            continue
        members = np.flatnonzero(cloud.label == key)
        numbers = np.unique(instance[members])
        if (numbers > 0).any():
            for number in numbers[numbers > 0]:
                found.append((name, int(number), members[instance[members] == number]))
        else:
            found.append((name, 1, members))
    return found


def hints_from_templates(
    cloud: PointCloud, templates: list[Template], axis: AxisFrame, instances_made: list[dict] | None = None,
) -> dict[str, SweepHint]:
    """A :class:`SweepHint` per instance of a sweep class or a small class, from design
    templates (a small one also gets its class's elevation template, if any).

    instances_made : the records of the segment's ``instances.json`` (class, number,
        template, mirrored), or None. The cross-section template a record names for an
        instance is used (mirrored across the axis when it matched mirrored). Otherwise,
        of the cross-section templates of the instance's class, the one whose mask lies
        nearest to the instance's median offset is used (left and right guardrails differ).
    The stations come from the instance's points. For classes in
    :data:`POINT_PROFILE_CLASSES` the template is used only when its mask is a disk (a
    circle is then fitted to the points); otherwise their profile comes from their points.

    >>> hints = hints_from_templates(cloud, read_templates("templates"), axis_frame(read_axis_csv("axis.csv")))  # doctest: +SKIP
    >>> hints["box_girder_1"].template.name, hints["box_girder_1"].source  # doctest: +SKIP
    ('box_girder', 'nearest offset')
    """
    from bridgetwin.segment.match import mirror_template

    made = {(r["class"], r["number"]): r for r in instances_made or []}
    hints: dict[str, SweepHint] = {}
    for name, number, members in instances(cloud):
        own = [t for t in templates if t.class_name == name and t.view == "cross" and t.anchor is not None]
        if (name not in SWEEP_CLASSES and name not in SMALL_CLASSES) or not own:
            continue
        side = next((t for t in templates if t.class_name == name and t.view == "longitudinal"), None)
        side = side if name in SMALL_CLASSES else None
        record = made.get((name, number))
        named = [t for t in own if record is not None and t.name == record["template"]]
        if named:
            best = mirror_template(named[0]) if record["mirrored"] else named[0]
            # where it matched, in the frame of the axis segment used (an estimated axis
            # lies off the design's); the completion registers it from there
            matched = record.get("matched_anchor")
            anchor = None if matched is None else (float(matched[0]), float(matched[1]))
            hints[f"{name}_{number}"] = SweepHint(template=best, anchor=anchor, source="segment", elevation=side)
            continue
        t_points = float(np.median(axis.to_sth(cloud.xyz[members[:: max(len(members) // 2000, 1)]])[:, 1]))

        def mask_offset(template: Template) -> float:
            cols = np.flatnonzero(template.mask.any(axis=0))
            return template.anchor[0] + (cols.mean() + 0.5) * template.pixel_size

        best = min(own, key=lambda t: abs(mask_offset(t) - t_points))
        anchor = None
        if name in SWEEP_CLASSES and (best.expected_count or 1) > 1:
            # one drawing of an element that repeats across the section (the girders of a
            # beam-and-slab deck, a guardrail on each side): drawn at one of them, placed at
            # this one's offset, mirrored across the axis when this one is on the other side
            if mask_offset(best) * t_points < 0:
                best = mirror_template(best)
            anchor = (float(best.anchor[0] + t_points - mask_offset(best)), float(best.anchor[1]))
        hints[f"{name}_{number}"] = SweepHint(template=best, anchor=anchor, source="nearest offset",
                                              elevation=side)
    return hints


def mesh_cloud(
    cloud: PointCloud,
    method: str = "auto",
    axis: AxisFrame | None = None,
    hints: dict[str, SweepHint] | None = None,
    config: MeshConfig = MeshConfig(),
    progress=None,
) -> list[MeshResult]:
    """One :class:`MeshResult` per element instance of the labeled ``cloud``.

    hints : per class name (or ``<class>_<instance>``) what template matching found,
        used by the sweep; without one the profile comes from the points
    progress : optional callable(name) told before each instance

    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> xyz = np.random.default_rng(0).uniform((-1, -1, 0), (1, 1, 6), (3000, 3))
    >>> cloud = PointCloud(xyz, label=np.full(3000, 3, np.uint8), instance=np.ones(3000, np.int32), classes={3: "pier"})
    >>> from bridgetwin.mesh.config import PartitionConfig
    >>> one_cell = MeshConfig(partition=PartitionConfig(cells=(1, 1, 1)))
    >>> [(r.name, r.ok) for r in mesh_cloud(cloud, "partition", config=one_cell)]
    [('pier_1', True)]
    """
    resolve_method(method, "", axis)
    found = instances(cloud)
    if not found:
        raise MeshError(f"{cloud.source}: no labeled element instances to mesh")
    for name in sorted({name for name, _, _ in found}):
        check_name(name, f"{cloud.source}: class", InputFileError)  # it names the mesh files
    hints = hints or {}
    ground = terrain_points(cloud)
    results = []
    for name, number, members in found:
        if progress is not None:
            progress(f"{name}_{number}")
        hint = hints.get(f"{name}_{number}", hints.get(name))
        try:
            result = mesh_instance(cloud.xyz[members], name, number, method, axis, hint, config, ground)
        except BridgetwinError as error:  # an instance-level failure of another kind
            result = MeshResult(name, number, method, None, len(members), 0.0, {}, str(error))
        except Exception as error:  # noqa: BLE001 - a library failing on one instance's points
            # (shapely, scipy's qhull, manifold) must not abort the others; it is recorded
            # in meshes.json and makes the stage exit non-zero
            result = MeshResult(name, number, method, None, len(members), 0.0, {},
                                f"{type(error).__name__}: {error}")
        results.append(result)
    return results
