"""Tolerances and thresholds of the mesh stage, in one documented place, grouped by
subject (the way trimesh groups its tolerances): ``clean``, ``partition``, ``sweep``,
``design``, ``across``, ``circle``, ``fit``, ``simplify`` and ``baseline``. A group is a
frozen dataclass; :class:`MeshConfig` holds one of each. Every number declares its bounds
(:func:`bridgetwin.core.config.bounded`), checked when a :class:`MeshConfig` is made. In
``project.toml`` and on the command line an option is named ``group.key`` (``[mesh]``
``partition.cells = [20, 2, 1]``, ``--set simplify.simplify_tolerance=0``).

Every length is in metres. Values given as a multiple of the point spacing scale with the
density of the cloud, so the same configuration works on 1 cm and on 10 cm data.

>>> MeshConfig(partition=PartitionConfig(cells=(20, 2, 1))).partition.cells
(20, 2, 1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bridgetwin.core.config import bounded, check_fields
from bridgetwin.core.errors import ParameterError
from bridgetwin.model.ontology import class_kinds

# What a class is comes from the ontology (``bt:shape``, ``bt:round``, ``bt:stepped``), so a
# class added there alone is meshed by the rule of its kind.
_KINDS = class_kinds()

#: Classes that follow the bridge axis (shape "along"): partitioned in the
#: station/offset/height frame, so a curved element stays curved. Other classes use a
#: principal-axes frame.
AXIS_CLASSES: frozenset[str] = _KINDS.along

#: Prismatic classes that ``auto`` meshes by sweeping their cross-section along the axis
#: (a box girder is hollow: partitioning cannot see its inner cell).
SWEEP_CLASSES: frozenset[str] = _KINDS.along

#: Swept classes whose profile never is their template's polygon (round ones): a pipe is
#: a few template pixels across (too coarse for its 0.2 m section), while the scanners see
#: most of its circumference along the bridge. A disk template gives a circle fitted to the
#: points (:mod:`bridgetwin.mesh.circle`); otherwise the profile comes from the points.
POINT_PROFILE_CLASSES: frozenset[str] = _KINDS.round

#: Classes that are prisms ACROSS the bridge (shape "across"): a section in (distance along
#: the axis, height) carried straight across the deck. An abutment (seat in front, back
#: wall behind the girder end) and a back wall span the deck width; a wing wall parallel to
#: the axis is its side view carried over its thickness. With a known axis, ``auto`` (and
#: ``sweep``) mesh them by sweeping their point-based section across the bridge along the
#: axis's ``right`` vector (:mod:`bridgetwin.mesh.across`); without an axis they are
#: partitioned.
ACROSS_CLASSES: frozenset[str] = _KINDS.across

#: Across classes whose section never rises towards the span ("stepped": an abutment's seat
#: lies in front of, and lower than, its back wall; a back wall is a rectangle). When no
#: side face shows their section, it is taken as the region behind and below their front
#: faces and top (:func:`bridgetwin.mesh.profile.stepped_profiles_from_points`); the other
#: across classes are then partitioned.
STEPPED_CLASSES: frozenset[str] = _KINDS.stepped

#: Classes along the axis that may be rails or a beam on posts standing apart (shape
#: "along", ``bt:posted``): when their points show regularly repeating posts, the sweep
#: meshes the continuous part and a box per post (:mod:`bridgetwin.mesh.posts`).
POSTED_CLASSES: frozenset[str] = _KINDS.posted

#: Classes that stand in the ground (``bt:onGround``, shape "vertical" or "across": piers,
#: abutments, walls; not a slab lying on the fill): their solids end at the ground surface
#: seen around them (:mod:`bridgetwin.mesh.terrain`).
GROUND_CUT_CLASSES: frozenset[str] = _KINDS.on_ground & (_KINDS.vertical | _KINDS.across)

#: Classes whose points are the ground surface (the ontology's terrain).
TERRAIN_CLASSES: frozenset[str] = _KINDS.terrain

METHODS: tuple[str, ...] = ("auto", "partition", "sweep", "alpha", "bpa", "poisson")


#: an explicit partition finer than this many cells per instance (each one a convex hull
#: and a boolean union) would run for hours
MAX_PARTITION_CELLS = 20_000
#: cells overlapping by more than this (metres) are no partition any more
MAX_OVERLAP = 100.0


def _low(default, low: float = 0.0, high: float | None = None):
    """A length, count or factor of at least ``low`` (0: none is negative)."""
    return bounded(default, low=low, high=high)


def _above(default):
    """A length or factor that must be positive (a pixel, a step, a resolution)."""
    return bounded(default, above=0.0)


def _share(default):
    """A share from 0 to 1."""
    return bounded(default, low=0.0, high=1.0)


@dataclass(frozen=True)
class CleanConfig:
    """Point cleaning before the hulls (``clean.*``): stray points, noise, and instances
    scattered by a labeling error over several elements.

    outlier_neighbours : k of the statistical outlier filter (mean distance to the k
        nearest neighbours)
    outlier_std : a point is stray when its mean k-NN distance exceeds the instance's
        median by this many robust standard deviations (1.4826 * MAD)
    outlier_support : ... unless this many other points lie within
        ``outlier_support_spacings`` point spacings of it (a sparsely scanned face of a
        small element, such as a bearing side seen by a few dozen points, is kept)
    outlier_support_spacings : radius of that support count, in point spacings
    outlier_min_points : instances with fewer points are not tested for stray points
        (a handful of points has no statistics; each of them is a scanned surface point
        as much as any other)
    denoise_neighbours : k of the local plane fit used to pull noisy points onto their
        surface before the hulls are taken
    denoise_min_points : instances with fewer points are not denoised: a few dozen
        points on a small element (a bearing) give neighbourhoods that reach across
        its faces, so their planes would pull points off the surface
    planarity : a neighbourhood is planar when its smallest covariance eigenvalue is
        below this share of the eigenvalue sum; only planar points are projected
    spacing_sample : points sampled to estimate the spacing (median 1-NN distance)

    component_gap_spacings : points closer than this many point spacings belong to one
        cluster (:func:`bridgetwin.mesh.robust.point_components`)
    component_apart : a cluster farther than this many times the largest cluster's
        size (bounding box diagonal) from it is points of another element; nearer
        clusters are partitioned together with it (a scan gap, or faces of a small
        element seen apart)
    component_min_points : such a far cluster of fewer points is an isolated speck
        and dropped; a larger one is meshed apart and united with the largest (a flat
        one as a plate one spacing thick)
    component_min_share : ... as is a far cluster holding less than this share of the
        instance's points
    """

    outlier_neighbours: int = _low(8, 1)
    outlier_std: float = _low(3.0)
    outlier_support: int = _low(1)
    outlier_support_spacings: float = _low(3.0)
    outlier_min_points: int = _low(24)
    denoise_neighbours: int = _low(16, 1)
    denoise_min_points: int = _low(500)
    planarity: float = _share(0.06)
    spacing_sample: int = _low(20000, 2)
    component_gap_spacings: float = _above(10.0)
    component_min_points: int = _low(8)
    component_min_share: float = _share(0.02)
    component_apart: float = _low(2.0)


@dataclass(frozen=True)
class PartitionConfig:
    """Partition into cells of similar size in the element's frame (``partition.*``).

    cells : cells per direction (along, cross 1, cross 2) for every partitioned instance
        instead of the automatic choice; None = automatic. At most
        ``MAX_PARTITION_CELLS`` cells in all
    overlap : overlap between neighbouring cells, metres, instead of
        ``overlap_spacings`` point spacings; None = automatic
    overlap_spacings : overlap between neighbouring cells, in point spacings
    min_cell_spacings : smallest cell edge, in point spacings
    along_share : cell length along the element, as a share of its cross cell size
    max_along_cell : longest cell along the element, metres, so that a change of section
        along it (a pier cap on its shaft) is followed closely
    curvature_tolerance : sagitta allowed for the chord of one cell along a curved
        axis (limits the cell length to sqrt(8 R tol))
    break_slice_spacings : slice thickness, in point spacings, of the search for
        section changes along the element (cell boundaries are put there)
    break_share : relative change of the section's width that counts as a change
    step_isolation_slices : a change with no other within this many slices is a step
        (a pier head on its column): cells do not overlap across it and the narrower
        part reaches into the wider one instead; changes closer together are gradual
        (a taper) and keep overlapping cells
    step_min_points : elements seen by fewer points have no steps (their slices hold
        too few points to place a face; a bearing of a hundred points)
    max_cells_cross : most cells in each cross direction
    max_cells_along : most cells along the element
    points_per_cell : the automatic partition has at least this many points per cell
        on average; an element seen by few points gets fewer, larger cells
    profile_spacings : pixel of the cross-section occupancy image used to estimate the
        element's thickness, in point spacings
    closed_profile_share : a filled cross-section covering less than this share of its
        convex hull is treated as an open outline (missing faces) and replaced by its hull
    min_cell_points : cells with fewer points are skipped; an instance with fewer
        points than this is meshed as one cell (the hull of all its points)
    flat_fill : a cell hull filling less than this share of its cell is flat (it holds
        one face only)
    flat_share : when more than this share of the points lies in flat cells, the cross
        cells are coarsened (the opposite faces were not seen) and the hulls redone;
        across first, then along
    pinch_overlaps : a union of cell hulls that touches itself at a vertex or an edge
        (two hulls meeting there, not overlapping: no closed shell) is made again with
        ``overlap_spacings`` these times larger, in turn, before it falls back to the
        convex hull (which filled in a hammerhead pier's sides, +60 % volume)
    partition_sample : an instance with more points is partitioned from this many of
        them (a seeded random subset; 0 = all): a pier of 200 000 points took 12 s;
        a demo pier of 57 000 points: 4.2 s, -0.7 % volume above ground; from 30 000:
        2.5 s, -1.4 %, the same mean deviation
    """

    cells: tuple[int, int, int] | None = _low(None, 1)
    overlap: float | None = _low(None, high=MAX_OVERLAP)
    overlap_spacings: float = _low(2.5)
    pinch_overlaps: tuple[float, ...] = _above((1.5, 2.0))
    min_cell_spacings: float = _low(8.0)
    along_share: float = _above(1.0)
    max_along_cell: float = _above(1.0)
    curvature_tolerance: float = _above(0.01)
    break_slice_spacings: float = _above(4.0)
    break_share: float = _low(0.2)
    step_isolation_slices: float = _low(1.5)
    step_min_points: int = _low(2000)
    max_cells_cross: int = _low(8, 1)
    max_cells_along: int = _low(400, 1)
    points_per_cell: int = _low(32, 1)
    profile_spacings: float = _above(1.5)
    closed_profile_share: float = _share(0.5)
    min_cell_points: int = _low(8)
    flat_fill: float = _share(0.1)
    flat_share: float = _share(0.2)
    partition_sample: int = _low(30000)


@dataclass(frozen=True)
class SweepConfig:
    """Sweeping a cross-section along the axis (``sweep.*``).

    sweep_pixel : pixel of the (t, h) occupancy image when the profile comes from the
        points (no template), metres
    sweep_close_pixels : morphological closing radius of that image, pixels
    template_shrinks : inward shifts of a template mask's outline tried by the sweep,
        pixels; masks are drawn grown (to catch noisy points when matching), and the
        shift whose outline lies closest to the instance's points is used
    template_misfit : when the points lie farther than this from the fitted template
        outline on average (metres), the profile comes from the points instead
    profile_epsilon : cv2.approxPolyDP tolerance of the profile outline, metres
    sweep_station_step : spacing of the sweep stations along the axis, metres
    sweep_sample : points of an instance (random subset) used for its station range and
        profile; the sweep needs the section, not every point

    Skewed ends of swept elements (:mod:`bridgetwin.mesh.ends`)
        trim_skewed_ends : cut a swept element at the skewed end lines its points show
        end_strips : strips across the element whose first and last stations give the
            end lines
        end_min_width : elements narrower than this are not cut, metres
        end_tolerance : a strip's end within this of the line lies on it, metres
        end_min_shift : an end is skewed when its line moves this far along the axis over
            the element's width, metres
        end_fit_share : ... and at least this share of the strips lies on it (strips whose
            end was not seen lie inside)

    Rails on posts (:mod:`bridgetwin.mesh.posts`, classes the ontology marks "posted")
        posts_cell : (t, h) cell of the section's occupancy, metres
        posts_station_bin : the element is cut into stretches this long along the axis; a
            cell's persistence is the share of stretches it holds a point in, metres (about
            a tenth of a post spacing: a post fills one stretch in ten)
        posts_continuous : cells at least this share of the highest persistence are the
            continuous part (rails, a beam); the points more than a cell away from them
            are post candidates
        posts_gap : post candidates farther apart along the axis than this are different
            posts, metres
        posts_min_points : a post holds at least this many points
        posts_max_length : a group of candidates longer than this along the axis is no
            post (a stretch of something else), metres
        posts_min_count : fewest posts; fewer, posts at no regular spacing, or posts
            whose spacing times their count covers less than half the element, and the
            element is swept whole
        posts_regularity : post distances may differ from a whole multiple of their
            median distance by this share of it (a post left unseen between two)
        posts_drift_piece : the rails are followed along the axis in pieces this long,
            metres (:func:`bridgetwin.mesh.objects._drift`): an estimated axis wanders
            some 4 cm in plan over 10-20 m (beam-slab), which pieces of 5 m left as a
            +12 % in the rails' volume; each piece still holds hundreds of rail points
    """

    sweep_pixel: float = _above(0.02)
    sweep_close_pixels: int = _low(3)
    template_shrinks: tuple[float, ...] = _low(tuple(round(0.05 * k, 2) for k in range(41)))
    profile_epsilon: float = _low(0.01)
    template_misfit: float = _low(0.25)
    sweep_station_step: float = _above(1.0)
    sweep_sample: int = _low(200000, 1)

    # rails or a beam on posts (:mod:`bridgetwin.mesh.posts`)
    posts_cell: float = _above(0.05)
    posts_station_bin: float = _above(0.25)
    posts_continuous: float = _share(0.3)
    posts_gap: float = _low(0.3)
    posts_min_points: int = _low(5, 1)
    posts_max_length: float = _low(0.6)
    posts_min_count: int = _low(5, 2)
    posts_regularity: float = _share(0.2)
    posts_drift_piece: float = _above(2.5)
    # skewed ends (:mod:`bridgetwin.mesh.ends`)
    trim_skewed_ends: bool = True
    end_strips: int = _low(12, 2)
    end_min_width: float = _low(1.0)
    end_tolerance: float = _low(0.1)
    end_min_shift: float = _low(0.15)
    end_fit_share: float = _share(0.7)


@dataclass(frozen=True)
class DesignConfig:
    """What the design (the matched templates) adds to the points (``design.*``): small
    elements placed as their design solid, and sections completed from the design.

    Small elements (:mod:`bridgetwin.mesh.design`, classes of shape "small")
        small_from_design : with the method ``auto`` and a template of the class, a small
            element is placed as its design solid (section and length from its templates,
            oriented by the axis, placed where its faces meet its points) instead of a hull
            of its points. On the demo bridge with segmented labels: +11 to +18 % volume
            (the 0.1 m template pixel against a 0.3 m height), against -5 to -97 % for
            the hulls
        design_seen_share : a direction in which the points span at least this share of
            the design's size was seen across: the size there is the points' range (1 =
            always the design's: a bearing's points include a few of the pier and girder
            lent to it by labeling, so their range is no size)
        design_misfit : a design solid whose points lie farther than this from it on
            average (metres) is refused, and the element meshed from its points
        design_range_quantiles : quantiles of the points taken as their range along
            each direction (robust to a stray point)

    Completion from design (:mod:`bridgetwin.mesh.complete`)
        complete_from_design : register the matched template's design section onto the
            points before the sweep fits it, and refuse it when it reaches too far (False
            = the template at its matched or design anchor, as drawn)
        completion_shrink : pixels the mask outline is moved inward to lie on the design
            faces (masks are drawn with the outline's pixels and one more: 1 to 2 px
            grown); the seen edges are then fitted to the points, the hidden ones stay
        completion_search : largest shift of the design section tried, metres, each way
            in t and h (an estimated axis lies centimetres to decimetres off the design's)
        completion_resolution : cell of the outline's distance field and finest shift, metres
        completion_cap : distances of points to the outline are capped at this when
            scoring a shift, metres (points of a neighbouring element do not pull it)
        completion_sample : points (random subset) scored per shift
        completion_reach : a design section reaching farther than this beyond the points'
            extent in (t, h) is refused, metres: the tolerance for the thickness of a part
            no scanner sees (a pavement layer under its seen top, an approach slab 0.3 m
            thick seen only from the road: a wrong template reaches metres beyond); the
            element is then meshed from its points alone, with a warning
        completion_seen_share : the points show the element's extent in t or h where they
            span at least this share of the design section's, within one strip
            ``completion_strip`` wide across that direction
        completion_strip : width of those strips, metres (a face across the direction
            lies in one)
        completion_inside, completion_inside_share : when more than this share of the
            points lies deeper than ``completion_inside`` metres inside the fitted design
            section (median over stretches along the axis), and the section is more than
            ``completion_inside_area`` times the area of the points' own section, the
            scanner saw through it (a thin steel web drawn a few coarse pixels wide): the
            profile comes from the points
        completion_margin : where the points show the element's extent in t or h (they
            span ``design_seen_share`` of the design's), the design section is cut to their
            range grown by this, metres (scanner noise)
        completion_piece : an element longer than 1.5 times this is registered in pieces
            of about this length, metres, each onto its own points, and swept moved by
            their moves, interpolated along the axis (an estimated axis wanders a few
            centimetres off the design's)
        completion_piece_gain : a piece moves off the place of the piece before it only
            when that lowers its points' distance to the outline by this share
        completion_piece_sample : points (random subset) of a piece scored per shift
        surface_reach : a mesh surface point within this distance of a scanned point is
            "from points", metres (about one point spacing of the demo scans, 5 cm, plus noise)
        surface_sample : surface points (area-weighted) sampled for those shares
    """

    small_from_design: bool = True
    design_seen_share: float = _share(1.0)
    design_misfit: float = _low(0.03)
    design_range_quantiles: tuple[float, float] = _share((0.005, 0.995))

    complete_from_design: bool = True
    completion_shrink: float = _low(1.5)
    completion_search: float = _low(0.3)
    completion_resolution: float = _above(0.01)
    completion_cap: float = _low(0.1)
    completion_sample: int = _low(3000, 1)
    completion_reach: float = _low(0.5)
    completion_margin: float = _low(0.01)
    completion_seen_share: float = _share(0.5)
    completion_strip: float = _above(0.2)
    completion_inside: float = _low(0.03)
    completion_inside_share: float = _share(0.1)
    completion_inside_area: float = _low(1.5)
    completion_piece: float = _above(5.0)
    completion_piece_gain: float = _share(0.3)
    completion_piece_sample: int = _low(1000, 1)
    surface_reach: float = _low(0.06)
    surface_sample: int = _low(4000, 1)


@dataclass(frozen=True)
class AcrossConfig:
    """Sweep across the bridge (``across.*``; :mod:`bridgetwin.mesh.across`, classes in
    ACROSS_CLASSES).

    across_side_band : points within this distance of either end of the element's
        extent across the bridge are its side faces, metres
    across_side_pixel : pixel of the (t, h) occupancy of a side face's points, metres
    across_side_share : a side face shows the section when its occupancy covers at
        least this share of the convex hull of all the points' (t, h); the section is
        then the occupancy of the side faces' points (points of neighbouring elements in
        the instance, such as the girder end in front of a back wall, are not there);
        with neither side face showing it, the section is the stepped one
        (STEPPED_CLASSES) or the element is partitioned
    across_fill_down : the section is filled from its top down to the lowest point (an
        element standing in the ground goes on below the ground line that was seen)
    across_min_turn_deg : the sweep runs along the element's own plan direction (the
        edge of the smallest rectangle around its plan points nearest the axis's right
        vector) when that turns from the right vector by at least this, degrees (a
        skewed abutment, a flared wing wall, or an abutment at the end of an estimated
        axis a degree off: over 13 m a degree smears a face over 0.23 m); else along
        the right vector
    across_pixel_spacings : pixel of the section's occupancy image, in point spacings of
        the points it is drawn from, when coarser than ``sweep_pixel`` (a face scanned
        at 10 cm still closes into one section)
    across_max_height : points more than this above the bridge axis (the deck top) are
        another element's (a guardrail, the pavement edge): an element across the bridge
        lies under the road, metres
    """

    across_side_band: float = _low(0.1)
    across_side_pixel: float = _above(0.1)
    across_side_share: float = _share(0.5)
    across_fill_down: bool = True
    across_max_height: float = _low(0.15)
    across_pixel_spacings: float = _low(0.4)
    across_min_turn_deg: float = _low(0.5, high=90.0)


@dataclass(frozen=True)
class CircleConfig:
    """Round profiles (``circle.*``; :mod:`bridgetwin.mesh.circle`): a template whose mask
    is a disk.

    disk_min_pixels : a mask narrower than this (pixels) is too coarse to be told a disk
    disk_min_iou : a mask is a disk when it overlaps the inscribed disk of its
        bounding box by this share (intersection over union) and is as wide as high
    circle_search : points farther than this many template radii from the template's
        disk centre are left out of the circle fit (points of other elements)
    circle_trials : circles through three random points tried (RANSAC)
    circle_sample : points (random subset) those circles are scored on
    circle_band : points within this distance of a circle support it, metres (a few
        scanner noise sigmas); they give the final least-squares fit and the stations
        swept through
    circle_min_points : fewest inliers for a circle (else the profile comes from the
        points' occupancy)
    circle_min_scale, circle_max_scale : the fitted radius must lie within these
        multiples of the template disk's radius (masks are drawn grown)
    circle_vertices : corners of the polygon swept for a circle (of the circle's area);
        such a mesh is not simplified afterwards
    design_radius_share : a template with the design section of a pipe keeps the
        design's radius when the fitted one lies within this share of it: scanner noise
        moves a fitted 0.1 m radius by 2 mm, its section's area by 4 %
    """

    disk_min_pixels: int = _low(4)
    disk_min_iou: float = _share(0.9)
    circle_search: float = _low(2.5)
    circle_trials: int = _low(300, 1)
    circle_sample: int = _low(2000, 3)
    circle_band: float = _low(0.015)
    circle_min_points: int = _low(20, 3)
    circle_min_scale: float = _low(0.2)
    circle_max_scale: float = _low(1.5)
    circle_vertices: int = _low(32, 3)
    design_radius_share: float = _share(0.1)


@dataclass(frozen=True)
class FitConfig:
    """Fitting a template profile to the points (``fit.*``; :mod:`bridgetwin.mesh.fit`).

    fit_profile : fit the template outline's edges to the instance's points (False =
        sweep the template outline as drawn, only moved inward)
    fit_simplify_pixels : the template outline is first simplified (Douglas-Peucker)
        with this tolerance, in template pixels, so pixel staircases on sloped faces
        become one edge
    fit_band_pixels : points within this distance of an outline edge, in template
        pixels, count as samples of that edge (a drawn outline is within a pixel of
        the true face); farther points are ignored
    fit_min_points : an edge is fitted only when at least this many points lie on it
    fit_min_extent : ... and when they cover this share of the edge's length
    fit_min_span : ... or at least this length, metres (a long face partly occluded)
    fit_min_density : ... and when they lie at least this share as densely (points per
        metre of edge) as on the median edge with points: a face under another element (a
        box girder's top under the pavement) gets only the few points segmentation lent
        it, hundreds of times fewer than a face the scanner saw
    fit_max_turn_deg : a fitted line turning more than this from its template edge is
        rejected (points of a neighbouring face), degrees
    fit_min_corner_deg : consecutive lines closer to parallel than this meet at the
        projection of their old corner, not at their (unstable) intersection, degrees
    fit_split_tolerance : an edge whose points bend away from its fitted line by more
        than this (median over a stretch of the edge) is split at the bend, metres;
        a few scanner noise sigmas
    fit_split_bins : stretches along an edge over which that median is taken
    fit_max_vertices : rings with this many vertices are not split further
    fit_iterations : rounds of assigning points to edges, fitting and splitting
    fit_max_area_change : a fitted section whose area differs from the template's by
        more than this share is rejected (the template outline is kept)
    fit_sample : points (random subset) used for the fit
    """

    fit_profile: bool = True
    fit_simplify_pixels: float = _low(0.75)
    fit_band_pixels: float = _low(1.5)
    fit_min_points: int = _low(20, 2)
    fit_min_extent: float = _share(0.2)
    fit_min_span: float = _low(0.5)
    fit_min_density: float = _share(0.01)
    fit_max_turn_deg: float = _low(25.0, high=180.0)
    fit_min_corner_deg: float = _low(10.0, high=90.0)
    fit_split_tolerance: float = _low(0.008)
    fit_split_bins: int = _low(8, 1)
    fit_max_vertices: int = _low(64, 3)
    fit_iterations: int = _low(4)
    fit_max_area_change: float = _low(0.3)
    fit_sample: int = _low(30000, 1)


@dataclass(frozen=True)
class SimplifyConfig:
    """Simplification of partitioned and swept meshes (``simplify.*``).

    simplify_tolerance : largest surface displacement allowed, metres (0 = keep)
    simplify_max_area_change : a simplified mesh whose surface area changed by more
        than this share is not used (a thin sliver partly collapsed)
    """

    simplify_tolerance: float = _low(0.005)
    simplify_max_area_change: float = _low(0.05)


@dataclass(frozen=True)
class GroundConfig:
    """Elements standing in the ground cut at its surface (``ground.*``,
    :mod:`bridgetwin.mesh.terrain`).

    ground_cut : cut them (False: filled down to their lowest point)
    ground_cell : plan cell of the ground surface, metres
    ground_margin : the terrain points within this of an element's plan box give its
        ground surface, metres
    ground_max_removed : a cut taking more than this share of an element's volume is
        refused, with a warning (what was labeled terrain there is no ground under it)
    """

    ground_cut: bool = True
    ground_cell: float = _above(0.5)
    ground_margin: float = _above(2.0)
    ground_max_removed: float = _share(0.5)


@dataclass(frozen=True)
class BaselineConfig:
    """The Open3D baselines (``baseline.*``).

    alpha_spacings : alpha of the alpha shape, in point spacings
    bpa_radii_spacings : ball radii of ball pivoting, in point spacings
    poisson_depth : octree depth of screened Poisson
    poisson_density_quantile : vertices of the lowest density quantile are trimmed
    baseline_max_points : points per instance handed to a baseline (random subset)
    """

    alpha_spacings: float = _above(4.0)
    bpa_radii_spacings: tuple[float, ...] = _above((1.5, 3.0, 6.0))
    poisson_depth: int = _low(8, 1, 16)
    poisson_density_quantile: float = _share(0.05)
    baseline_max_points: int = _low(60000, 1)


@dataclass(frozen=True)
class MeshConfig:
    """Parameters of partition-based reconstruction, sweep, simplification and baselines,
    one group per subject (each documented in its class)."""

    clean: CleanConfig = field(default_factory=CleanConfig)
    partition: PartitionConfig = field(default_factory=PartitionConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    design: DesignConfig = field(default_factory=DesignConfig)
    across: AcrossConfig = field(default_factory=AcrossConfig)
    circle: CircleConfig = field(default_factory=CircleConfig)
    fit: FitConfig = field(default_factory=FitConfig)
    simplify: SimplifyConfig = field(default_factory=SimplifyConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)

    def __post_init__(self) -> None:
        check_fields(self, "mesh")
        cells = self.partition.cells
        if cells is not None and math.prod(cells) > MAX_PARTITION_CELLS:
            raise ParameterError(
                f"mesh: partition.cells = {','.join(map(str, cells))} makes {math.prod(cells):,} partition cells per "
                f"instance, more than {MAX_PARTITION_CELLS:,} can be meshed in reasonable time; give fewer cells"
            )
