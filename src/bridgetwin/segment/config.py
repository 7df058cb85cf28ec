"""Every threshold and tolerance of the segment stage, in one place, grouped by subject
(the way trimesh groups its tolerances): ``section``, ``match``, ``claim``, ``split``,
``ground`` and ``instance``. A group is a frozen dataclass; :class:`SegmentConfig` holds one
of each. Every number declares its bounds (:func:`bridgetwin.core.config.bounded`), checked
when a :class:`SegmentConfig` is made. In ``project.toml`` and on the command line an option
is named ``group.key`` (``[segment]`` ``match.t1 = 0.8``, ``--set match.t1=0.8``).

>>> SegmentConfig(match=MatchConfig(t1=0.8)).match.t1
0.8
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from bridgetwin.core.config import bounded, check_fields
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.names import check_name
from bridgetwin.model.ontology import class_kinds


#: no length option of a bridge's segmentation is longer than this, metres
MAX_LENGTH = 10_000.0


def _length(default, *, above: float | None = None, low: float | None = 0.0):
    """A length option in metres, at most :data:`MAX_LENGTH`."""
    return bounded(default, above=above, low=None if above is not None else low, high=MAX_LENGTH)


def _share(default):
    """A score, share or fraction from 0 to 1."""
    return bounded(default, low=0.0, high=1.0)


def _classes(pick):
    """Class names from the ontology's kinds (a tuple, sorted)."""
    return field(default_factory=lambda: tuple(sorted(pick(class_kinds()))))


@dataclass(frozen=True)
class SectionConfig:
    """How the cloud is cut into section images (``section.*``).

    Lengths are metres throughout, so one configuration serves every pixel size; those
    applied on the pixel grid are rounded to whole pixels (:meth:`SegmentConfig.pixels`).

    pixel_size : section image pixel (= voxel edge), metres; templates of another pixel
        size are rescaled to it
    thickness : cross-section slice thickness along the axis, metres; None = automatic
        (:func:`bridgetwin.segment.sections.auto_thickness`)
    min_thickness, max_thickness : bounds of the automatic thickness, metres
    origin : station, metres, of one boundary between cross-sections: they lie at
        ``origin`` + k ``thickness``. Where the boundaries fall on the elements changes
        what each section shows (a pier cap whole in one, or half in two); ``bench/
        typologies.py --origins`` measures how much the labels depend on it
    longitudinal_offsets : offsets t (metres) of longitudinal sections (unrolled
        elevations); empty = none. Used by templates whose view is "longitudinal"
    longitudinal_thickness : width of a longitudinal slab across the axis, metres
    max_stack_bytes : the section images of one view may take at most this many bytes
        (one per pixel); finer pixels or thinner slices are refused before allocating
    max_template_pixels : a template larger than this (height x width) is refused; it
        would match for minutes and is no element's neighbourhood any more
    max_image_side : longest image side in pixels; the extent is clipped to the
        0.1-99.9 % quantiles of the points when the full extent would be larger
    extent_margin : only sections within this many metres of the deck's extent along the
        axis are matched (vegetation and ground beyond the bridge ends are not the
        bridge); None = every section
    deck_band : (half offset width, half height) in metres of the band around the axis
        whose points mark where the deck exists
    skew_deg : (start, end) angle of the cross-sections to the axis normal at the two
        ends of the axis, degrees (positive: the right side further along); None = each
        end's estimated from its faces within ``skew_reach`` metres
        (:func:`bridgetwin.segment.sections.estimate_skew`, which ``skew_levels``,
        ``skew_max_deg``, ``skew_min_deg`` and ``skew_min_gain`` steer). A skewed
        abutment cut square shows a piece of its face in each of several sections, and
        its template, cut where the face was whole, matched none of them (box-column's
        first abutment: best score 0.47)
    """

    pixel_size: float = _length(0.10, above=0.0)
    thickness: float | None = _length(None, above=0.0)
    min_thickness: float = _length(0.5, above=0.0)
    max_thickness: float = _length(1.0, above=0.0)
    origin: float = _length(0.0, low=-MAX_LENGTH)
    longitudinal_offsets: tuple[float, ...] = bounded((), low=-MAX_LENGTH, high=MAX_LENGTH)
    longitudinal_thickness: float = _length(2.0, above=0.0)
    max_image_side: int = bounded(2000, low=1, high=2**40)
    max_stack_bytes: int = bounded(2**30, low=1, high=2**40)
    max_template_pixels: int = bounded(1_000_000, low=1, high=2**40)
    extent_margin: float | None = _length(2.0)
    deck_band: tuple[float, float] = _length((3.0, 0.5))
    skew_deg: tuple[float, float] | None = bounded(None, low=-60.0, high=60.0)
    skew_reach: float = _length(25.0, above=0.0)
    skew_levels: int = bounded(10, low=2, high=10_000)
    skew_max_deg: float = bounded(45.0, low=0.0, high=60.0)
    skew_min_deg: float = bounded(1.5, low=0.0, high=60.0)
    skew_min_gain: float = bounded(1.3, low=1.0, high=1000.0)


@dataclass(frozen=True)
class MatchConfig:
    """Which template matches stand (``match.*``): scores, reaches, support, search and
    the deck rules.

    t1, t2 : score > t1 accepted, t2 <= score <= t1 uncertain, score < t2 rejected
    uncertain : what to do with uncertain matches: accept, reject, or ask a person
    anchor_reach : a template with a design anchor (its place in the design section) is
        looked for within this many metres of the anchor's height; None = everywhere
    offset_reach : a template with a design anchor is looked for within this many metres
        of the anchor's offset or of its mirror across the axis; None = at every offset
    along_reach : both reaches for a template of ``along_classes`` (default: the
        ontology's classes of shape "along": decks, railings, pipes), which keeps its
        place in the section all along the bridge (a railing template two metres inside
        the deck edge finds the girder's webs); None = the reaches above
    blur_sigma : Gaussian blur (metres) of section and template before correlation
    close_gaps : a template of an element seen face-on (an abutment wall in a
        cross-section, a pier's face: :func:`~bridgetwin.segment.match.seen_face_on`) is
        correlated on images, its own and the section's, whose gaps of a pixel are closed
        (a morphological closing): a face is scanned at about the pixel size, a speckle
        whose gaps fall elsewhere in every slice; the support checks still count the
        points themselves
    min_contrast : a window whose grey variance is below this fraction of the template's
        scores 0 (an empty or nearly empty window has no meaningful normalized score)
    min_support : a match needs points near at least this fraction of the element's own
        pixels (its outline in the template): the context alone is not the element
    min_small_support : a small element (its mask's bounding box under a quarter of its
        template window, the rest context) needs points near at least this fraction of its own pixels
        farther than ``support_reach`` from the context (or, when it has none, in the
        pixel itself on its pixels off the context lines): it is seen whole, while a
        look-alike nearby (a girder corner for a bearing) has points only on the context
    side_face : a small element also passes that check when one of its side faces (its own
        pixels in the first or last column of their bounding box) holds points in the
        pixels themselves on at least ``min_small_support`` of them: a scanner beside a
        tall pier sees only the outer face of a bearing, the rest is hidden
    support_reach : metres from a point within which an element pixel counts as having
        points (0 = its own pixel only)
    min_shape : the element's own outline (a contextual template without its context)
        must score at least this against the section near its mask where it matches
    element_reach : metres the mask grows for that comparison
    continue_reach : a contextual element whose own pixels reach the bottom row of its
        template window goes on below it (a pier head into its shaft): a match needs a
        point within this many metres below the window, between those bottom pixels'
        outer columns widened by ``element_reach`` (an abutment seat with only the ground
        in its window is no pier head); None = no such check
    min_context : the context alone (template without the element) must score at least
        this where a contextual template matches
    min_context_seen : ... unless the match is accepted (score > t1) and points lie near
        fewer than this share of the context's pixels there: a context the scan does not
        show is hidden, not contradicted (the road inside a wing wall on an embankment no
        scanner looks at); not for ``along_classes``, whose flat slab fits anywhere
        without its context
    refine_reach : metres a small element's match may move to where its own outline fits
        best (0 = keep the place the whole template scored best)
    refine_drop : that move goes only to places where the whole template scores at most
        this much below the match
    mirror : a cross-section template whose window lies on one side of the axis and that
        stands for elements on both sides (expected count unknown or >= 2) is also looked
        for mirrored across the axis, each copy on its own side with half the expected
        count (the bearing right of the axis is the mirror image of the left one)
    track : a cross-section template's matches are followed into the next sections where
        its element drifts out of reach of the design anchor (a flared wing wall;
        :func:`~bridgetwin.segment.match.track_drift`); not those of ``along_classes``
    nms_overlap : a second match of a template must lie at least this fraction of the
        template size away from a better one
    max_matches : cap of matches per template and section when expected_count is unknown
    search : rotation/scale search for every template (in addition to the ranges a
        template declares itself)
    search_rotation : rotation range (degrees) searched when ``search`` is on
    search_scale : scale range searched when ``search`` is on
    search_max_width : the search is for elements up to this wide, metres (deck-wide
        elements lie square to the cross-section by construction)
    rotation_step : degrees between searched rotations
    scale_step : step between searched scales
    foot_crops : shares of its mask height at which a template of ``foot_crop_classes``
        at most ``foot_crop_width`` metres wide is also tried cut off below: a wall seen
        edge-on in the section (a wing wall along the axis) shows more or less of its
        height as the embankment falls along it, where a wall across the section (a back
        wall, an abutment) keeps its height. () = whole templates only, the default:
        (0.65, 0.35) on every wall lowered the demo's abutment IoU from 0.96 to 0.79, and
        on narrow ones only, a cropped wing-wall line matched railing posts (a box-girder
        bridge's railing IoU 0.96 -> 0.74)
    foot_crop_classes : default: the ontology's bt:onGround classes that are not
        "vertical": a pier is told from an abutment seat by its shaft going on down, and
        cut off, its head alone would match the seat
    shaft_crops : shares of its mask height at which a template of ``shaft_crop_classes``
        (of any width) is also tried cut off below: piers stand on the terrain, which
        rises towards the abutments, and a pier labeled at mid-valley is taller than the
        piers near the ends (a 6.2 m pier's template scored 0.42-0.46 on the 3.4 m end
        piers). Half the height keeps the head and a shaft going on down, which an
        abutment seat lacks. Only a template whose element ends in its window is cut (a
        head template running on out of its window fits any height already), and a cut
        is tried only where it has context to tell a foot from (``foot_columns``). The
        shaft below the cut is labeled by its continuation.
    shaft_crop_classes : default: the ontology's bt:onGround "vertical" classes
    deck_width : a cross-section template whose element is at least this many metres wide
        spans the deck; one drawn resting on another such element of a class not in
        ``ground.ground_classes`` (a pavement on the girder: the other's mask covers at
        least ``bearer_cover`` of its context below its mask, both placed by their design
        anchors) is kept in a section only where that other element is matched too (a
        flat abutment wall top at deck height, guardrails and all, has no girder under
        it); None = no such rule
    bearer_cover : that share of a resting element's context below it that its bearer's
        mask must cover
    deck_classes, carried_classes : classes that carry the deck's load / that the deck
        carries (structural roles "deck" and "load" in the ontology): a cross-section
        match of a carried class stands only in a section where a deck class is matched
        too (a railing template finds posts in the ground and wing-wall tops beyond the
        deck; a deck it needs); empty = no such rule
    lying_classes, lying_reach : a cross-section match of a class that lies on the ground
        (the ontology's bt:onGround "along" classes: an approach slab on the fill) stands
        only where its element's bottom is at most ``lying_reach`` metres above the
        terrain under it (the ground's level in the plan cells below it,
        :class:`~bridgetwin.segment.refine.Terrain`): over a span the terrain is the valley
        floor, and a slab there is the deck; where no terrain is known under it the match
        stands; lying_reach None = no such rule
    end_classes, end_reach, end_clearance : a cross-section match of a class that
        stands only at the bridge's ends (the ontology's bt:atEnds classes: abutments,
        their walls, approach slabs) stands only in sections within ``end_reach`` metres
        of an end of the span (the stations where the terrain near the axis lies more
        than ``end_clearance`` below it, :func:`~bridgetwin.segment.refine.span_ends`):
        a hammerhead pier's head looks like an abutment wall; end_reach None = no such
        rule, and none without a span over the terrain
    inner_classes, inner_margin : a cross-section match of a class that stands between
        the ends (the ontology's substructure and bt:onGround classes that are neither
        bt:atEnds nor small: piers and pier caps) stands only in sections at least
        ``inner_margin`` metres inside the span's ends: an abutment's front face is a wall
        pier's look-alike, and no pier stands against an abutment (random-1: the design
        wall-pier template took 2142 of the abutment's 5782 points); an abutment's seat
        under the girders is a pier cap's (beam-slab with its sections cut 0.5 m further
        on: the derived pier-cap template took 2165 of the seats' 6014 points); None = no
        such rule
    end_run_classes, end_run_gap : a class of those that stands across the axis (the
        ontology's bt:atEnds classes of shape "across": an abutment, its walls) keeps at
        each end of the span only its matches in the row of sections, none more than
        ``end_run_gap`` metres from the next, that comes nearest to that end
        (:func:`~bridgetwin.segment.deck.behind_the_end_run`): a back wall's template,
        the road's top line and little else, matches the road on the embankment too,
        beyond the approach slab (5 m from the wall on random-3); a wing wall's design
        template matches its wall with holes of 2-4 m (a gap of 2 m cut slab-wall's wing
        walls from 0.45 to 0.11); end_run_gap None = no such rule
    end_tail_classes : a class at the ends that runs along the axis (the ontology's
        bt:atEnds classes of shape "along": an approach slab) keeps, at each end, no
        uncertain match farther out from the span than its accepted ones there
        (:func:`~bridgetwin.segment.deck.past_the_accepted`): its section is the same all
        along it, and past its end its template half fits the road on the embankment. Not
        the walls: a flared wing wall's last slices are uncertain and still the wall (the
        rule took 0.07-0.17 of their IoU); empty = no such rule
    """

    t1: float = _share(0.75)
    t2: float = _share(0.50)
    uncertain: Literal["accept", "reject", "ask"] = "accept"
    anchor_reach: float | None = _length(2.0)
    offset_reach: float | None = _length(2.0)
    along_reach: float | None = _length(0.75)
    along_classes: tuple[str, ...] = _classes(lambda kinds: kinds.along)
    blur_sigma: float = _length(0.10)
    close_gaps: bool = True
    min_contrast: float = _share(0.05)
    min_support: float = _share(0.3)
    min_small_support: float = _share(0.7)
    side_face: bool = True
    support_reach: float = _length(0.10)
    min_shape: float = _share(0.4)
    element_reach: float = _length(0.20)
    continue_reach: float | None = _length(0.5, above=0.0)
    min_context: float = _share(0.3)
    min_context_seen: float = _share(0.2)
    refine_reach: float = _length(0.20)
    refine_drop: float = _share(0.1)
    mirror: bool = True
    track: bool = True
    nms_overlap: float = bounded(0.5, low=0.0, high=100.0)
    max_matches: int = bounded(8, low=1, high=100_000)
    search: bool = False
    search_rotation: tuple[float, float] = bounded((-15.0, 15.0), low=-180.0, high=180.0)
    search_scale: tuple[float, float] = bounded((0.8, 1.2), above=0.0, high=100.0)
    search_max_width: float = _length(8.0)
    rotation_step: float = _length(7.5, above=0.0)
    scale_step: float = _length(0.2, above=0.0)
    foot_crops: tuple[float, ...] = bounded((), above=0.0, high=1.0)
    foot_crop_width: float = _length(1.5, above=0.0)
    foot_crop_classes: tuple[str, ...] = _classes(lambda kinds: kinds.on_ground - kinds.vertical)
    shaft_crops: tuple[float, ...] = bounded((0.5,), above=0.0, high=1.0)
    shaft_crop_classes: tuple[str, ...] = _classes(lambda kinds: kinds.on_ground & kinds.vertical)
    deck_width: float | None = _length(8.0, above=0.0)
    bearer_cover: float = _share(0.5)
    deck_classes: tuple[str, ...] = _classes(lambda kinds: kinds.deck)
    carried_classes: tuple[str, ...] = _classes(lambda kinds: kinds.carried)
    lying_classes: tuple[str, ...] = _classes(lambda kinds: kinds.on_ground & kinds.along)
    lying_reach: float | None = _length(1.0)
    end_classes: tuple[str, ...] = _classes(lambda kinds: kinds.at_ends)
    end_reach: float | None = _length(15.0)
    end_clearance: float = _length(2.5)
    inner_classes: tuple[str, ...] = _classes(
        lambda kinds: (kinds.on_ground | kinds.substructure) - kinds.at_ends - kinds.small)
    inner_margin: float | None = _length(2.0)
    end_run_classes: tuple[str, ...] = _classes(lambda kinds: kinds.at_ends & kinds.across)
    end_run_gap: float | None = _length(4.0)
    end_tail_classes: tuple[str, ...] = _classes(lambda kinds: kinds.at_ends & kinds.along)


@dataclass(frozen=True)
class ClaimConfig:
    """Which match labels which pixels and points (``claim.*``).

    mask_dilation : metres the element mask grows for labeling (scan noise); the grown
        ring only takes pixels no match claims with its own mask
    ring_reach : a point labeled by that grown ring takes the class of its nearest point
        labeled by an own mask within this many metres in 3D (the cantilever tip under a
        guardrail's ring stays girder); None = the ring keeps its pixels whole
    spread : metres along the axis: a match also labels its mask in the neighbouring
        sections on either side within this distance (rounded to whole slices) that have
        no match of its template, below their own matches (elements seen in only some
        slices, e.g. a round pier whose off-centre slices are narrower chords)
    spread_small : small elements (:func:`bridgetwin.segment.match.is_small`) are lent
        too, to neighbouring sections without a match of their template within half its
        window (a bearing whose hidden faces leave one slice without a match); else only
        larger elements are lent, to sections without any match of their template
    tie_margin : where two element masks claim a pixel, the smaller (more specific) mask
        gets this much added to its score against the larger (0 = the higher score
        always wins); the rule looks at the two masks only, not at the rest of the section
    grow_reach, grow_steps : an unlabeled point off the terrain within ``grow_reach``
        metres of labeled points takes their majority class, ``grow_steps`` times over
        (:func:`bridgetwin.segment.refine.grow_labels`); None = no growing. A class of
        ``match.along_classes`` grows only into points whose cross-section pixel, or one
        next to it in that section or the neighbouring ones, its matches won
    still_classes : classes whose labels never grow, the ontology's small elements by
        default: a bearing's template holds the whole bearing, and a metre of growing
        (its own size) took the pier top under it. Not every template that is small in
        its window: a wing wall is a thin strip in each section, and its face between two
        sections' masks is what growing is for
    standing_classes : classes that stand on the ground, the ontology's bt:onGround
        "vertical" ones by default (piers): in a cross-section, a match of one goes on down
        from its mask's foot through the occupied pixels below it, not only from its
        window's bottom edge: a pier template drawn at a pier 4 m tall ends at that pier's
        foot, and on a 9 m pier it labeled the top 5 m only
    """

    mask_dilation: float = _length(0.10)
    ring_reach: float | None = _length(0.2, above=0.0)
    spread: float = _length(1.0)
    spread_small: bool = True
    tie_margin: float = _share(0.1)
    grow_reach: float | None = _length(0.25, above=0.0)
    grow_steps: int = bounded(4, low=1, high=100)
    still_classes: tuple[str, ...] = _classes(lambda kinds: kinds.small)
    standing_classes: tuple[str, ...] = _classes(lambda kinds: kinds.on_ground & kinds.vertical)


@dataclass(frozen=True)
class SplitConfig:
    """Pixels that two elements share, split point by point (``split.*``).

    line_tolerance : metres; where a straight line of a section (girder soffit, deck top,
        pier top) runs through a small element's mask and beyond, the points of the
        shared pixels within this distance of the line (fitted to its points outside the
        mask) go back to the line, point by point rather than by pixel; None = by pixel
        only. The line is a plane across the slab (station or offset as third
        coordinate), so a soffit on a grade within a thick slice stays one line. A run
        across a filled area (a pier-head or wall face seen in a thick slice) is no line:
        the element keeps those pixels, and their points within this distance of the
        plane of the face's points outside the mask go back to the face (all of them
        when those points are not one plane)
    line_reclaim : with ``line_tolerance``, the points of those shared pixels farther than
        it from the line on the element's side (the side of the element's other points:
        a bearing's top just under the soffit) go to the element even where the line
        held the pixel
    foot_reach : metres below a small element's mask searched for the surface it stands on
        (a road divider or a guardrail kerb on the pavement: the template may draw the
        pavement where the scan holds the element's foot); the pixels from the mask down to
        that surface are split point by point against the surface's fitted plane
        (:func:`bridgetwin.segment.refine.split_feet`); None = by pixel only
    foot_tolerance : metres; in that split, points more than this above the surface's
        plane go to the element, those within it to the surface
    depth_tolerance : metres across the slab; a larger element whose mask fills a slice's
        image face-on (an abutment wall in the slice where the girder ends) ends at its
        face: its points farther than this beyond that face (fitted to its other points in
        the slice, which must lie within this of it) take the class the neighbouring slice
        on that side holds in their pixel (:func:`bridgetwin.segment.refine.split_depth`);
        None = by pixel only (and no split at a wall's face either)
    wall_classes, ending_classes, wall_reach : walls across the axis (the ontology's shape
        "across"), whose top is level with the road, and the elements that end at their
        faces, coming from the span (those of shape "along" that stand on no ground: the
        deck and what it carries, not an approach slab, which goes on behind the wall).
        A wall's ring keeps the lines through its mask that the mask gives up (the road
        over a wing wall's top: :func:`bridgetwin.segment.label.claim_image`). In a slice
        where an element of ``ending_classes`` ends (the deck at its back wall), its points
        at the top of such a wall's own match (within ``wall_reach`` metres of its mask's
        top row) that lie more than ``depth_tolerance`` behind the wall's face are the
        wall's (:func:`bridgetwin.segment.label.wall_ends`): the deck's mask wins that row
    end_wall_classes, over_wall_classes : walls at the bridge's ends (the ontology's
        "atEnds" and shape "across": an abutment, its back wall) whose templates say how far
        they reach along the axis, and the elements (shape "along": the deck, the approach
        slab) whose points on the road over such a wall, behind its face and within the
        depth of its top, are the wall's, and so are those within its depth in its mask
        that a wall running back from it (a wing wall) won
        (:func:`bridgetwin.segment.label.within_walls`); the face split keeps such a
        wall's points within its depth behind its face
        (:func:`bridgetwin.segment.label.slab_faces`)
    """

    line_tolerance: float | None = _length(0.015)
    line_reclaim: bool = True
    foot_reach: float | None = _length(0.2, above=0.0)
    foot_tolerance: float = _length(0.01)
    depth_tolerance: float | None = _length(0.05)
    wall_classes: tuple[str, ...] = _classes(lambda kinds: kinds.across - kinds.small)
    ending_classes: tuple[str, ...] = _classes(lambda kinds: kinds.along - kinds.on_ground)
    wall_reach: float = _length(0.2)
    end_wall_classes: tuple[str, ...] = _classes(lambda kinds: kinds.at_ends & kinds.across)
    over_wall_classes: tuple[str, ...] = _classes(lambda kinds: kinds.along)


@dataclass(frozen=True)
class GroundConfig:
    """The terrain, and the labels of ground classes near it (``ground.*``).

    ground_classes : classes of elements founded on the ground (their masks reach it);
        default: those the ontology marks bt:onGround
    ground_clearance : a point of a ground class at most this many metres above the
        terrain is ground and left unlabeled (a section pixel is coarser than where an
        abutment or a pier meets the ground); None = keep every label
    ground_rise, ground_rise_reach : such a point at the road's level (within the half
        height of ``deck_band`` of the axis) is left unlabeled only where its class
        goes on up by more than ``ground_rise`` metres within ``ground_rise_reach`` metres
        around it (the foot of a pier or a wall, up to a slice's thickness in front of a
        wall's face); where nothing of the class rises above it, it is the element's own
        top at the terrain's level (an approach slab in the road, a back wall or wing wall
        top level with the embankment) and keeps its label, unless the terrain climbs onto
        the road's level in its station (the road on the embankment beyond the walls:
        :func:`~bridgetwin.segment.refine.open_road`); ground_rise None = every such point
        is ground
    ground_cell : plan cell edge (metres) of the terrain: the lowest point of each cell
    ground_reach, ground_slope : a cell is terrain only where its lowest point lies at
        most ``ground_slope * ground_reach`` metres above every cell within
        ``ground_reach`` metres (a pier top with nothing scanned under it is not terrain)
    ground_step : from those cells the terrain grows over every cell whose lowest point is
        at most this many metres above a neighbouring terrain cell's (the ground rising
        steeply to an abutment is terrain all the way up; a support top, behind a vertical
        face, is not); None = no growing
    terrain_label : the points still unlabeled at the end that lie on the terrain (as
        ``ground_clearance`` tells) get this class, the ontology's terrain by default:
        the mesh stage cuts what stands in the ground at the surface they show; None =
        they stay unlabeled
    """

    ground_classes: tuple[str, ...] = _classes(lambda kinds: kinds.on_ground)
    terrain_label: str | None = field(default_factory=lambda: min(class_kinds().terrain, default=None))
    ground_clearance: float | None = _length(0.1)
    ground_rise: float | None = _length(0.3, above=0.0)
    ground_rise_reach: float = _length(1.0, above=0.0)
    ground_cell: float = _length(0.25, above=0.0)
    ground_reach: float = _length(3.0, above=0.0)
    ground_slope: float = _length(0.5)
    ground_step: float | None = _length(0.3, above=0.0)


@dataclass(frozen=True)
class InstanceConfig:
    """How a class's points become element instances (``instance.*``).

    instance_gap : voxel edge (metres) of the 26-connected components that make a class's
        points into instances; parts closer than about this join one instance
    instance_merge_gap, instance_merge_reach : components of one class at most
        ``instance_merge_gap`` metres apart along the axis whose mean offsets and heights
        differ by at most ``instance_merge_reach`` metres are fragments of one instance
    instance_hole_ratio : such components also join across a longer hole along the axis,
        up to this many times the shorter one's length (a girder whose matches miss a few
        slices); piers and bearings in a row are many times their length apart
    instance_across_ratio : components whose station and height ranges overlap and whose
        offset ranges are at most this many times the larger one's section (its width
        across or its height, metres) apart are the parts of one element across the
        bridge (an abutment with its middle hidden); two bearings, guardrails or drain
        pipes lie farther apart than that (:func:`bridgetwin.segment.instances._merge_fragments`)
    instance_along_ratio : a component at least this many times longer along the axis
        than its section (width across or height) runs along the bridge (a pier or a
        bearing is not; a section is taken as at least ``instance_gap``): the components
        within its offset and height ranges join it, however far along (a road divider
        whose middle was missed)
    instance_along_share : so does a component spanning more than this share of the
        class's labeled stations; a class whose every instance does runs along the bridge
    instance_continuous : components on one line (as for ``instance_merge_gap``) of a
        class of shape "along" that stands on no ground join across a hole of any length:
        a pavement, a road divider or a girder carried by the bridge is one element from
        end to end, however much of it a vehicle or the matching hid (a 12 m wide
        pavement is never ``instance_along_ratio`` times longer than wide); approach slabs
        stand on the ground, and the two at the ends of the bridge stay two
    min_instance_points : smaller components keep their class but get no instance
    min_small_instance_points : the same for small elements (bearings), whose every
        component of this many points is an element instance
    """

    instance_gap: float = _length(0.5, above=0.0)
    instance_merge_gap: float = _length(6.0)
    instance_merge_reach: float = _length(1.0)
    instance_hole_ratio: float = _length(1.0)
    instance_across_ratio: float = _length(2.0)
    instance_along_ratio: float = _length(20.0)
    instance_along_share: float = _share(0.5)
    instance_continuous: bool = True
    min_instance_points: int = bounded(50, low=1, high=2**40)
    min_small_instance_points: int = bounded(10, low=1, high=2**40)


@dataclass(frozen=True)
class SegmentConfig:
    """Options of template-matching segmentation, one group per subject.

    section : :class:`SectionConfig`, the section images
    match : :class:`MatchConfig`, which template matches stand
    claim : :class:`ClaimConfig`, which match labels which pixels and points
    split : :class:`SplitConfig`, shared pixels split point by point
    ground : :class:`GroundConfig`, the terrain
    instance : :class:`InstanceConfig`, element instances
    """

    section: SectionConfig = field(default_factory=SectionConfig)
    match: MatchConfig = field(default_factory=MatchConfig)
    claim: ClaimConfig = field(default_factory=ClaimConfig)
    split: SplitConfig = field(default_factory=SplitConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    instance: InstanceConfig = field(default_factory=InstanceConfig)

    def __post_init__(self) -> None:
        check_fields(self, "segment")
        if self.ground.terrain_label is not None:  # it becomes a class of the labeled cloud
            check_name(self.ground.terrain_label, "segment: ground.terrain_label")
        if self.match.t2 > self.match.t1:
            raise ParameterError(
                f"segment: thresholds need match.t2 <= match.t1, got t1={self.match.t1}, t2={self.match.t2}"
            )

    def pixels(self, metres: float) -> int:
        """A length in metres as whole pixels of ``section.pixel_size`` (rounded, >= 0)."""
        return max(int(round(metres / self.section.pixel_size)), 0)

    @property
    def blur_pixels(self) -> float:
        """``match.blur_sigma`` in pixels (fractional)."""
        return self.match.blur_sigma / self.section.pixel_size
