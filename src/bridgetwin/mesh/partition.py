"""Partition-based reconstruction (paper section 3.2.2).

An instance's points are split into cells of similar size along the element's own frame,
neighbouring cells overlapping so they share points; the convex hull of each cell is taken
and the hulls are united with manifold3d into one closed, watertight, manifold mesh.

The paper leaves the number of cells and the overlap to the user's intuition; here they
follow from the element's extent, its thickness (from its cross-section), the point spacing
and the completeness along the element (gaps are bridged by the cells beside them), and can
be overridden. The values used are returned as :class:`PartitionParams`.

An instance whose points lie in separate clusters (a labeling error that spread it over
several elements) is meshed cluster by cluster and united, isolated specks dropped; where
the section steps (a pier head on its column) the cells meet at the step instead of
overlapping across it, so no hull fills in a cone under the wider part.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.frames import ElementFrame, pca_frame
from bridgetwin.mesh.geometry import manifold_to_arrays
from bridgetwin.mesh.robust import (
    denoise_to_planes,
    estimate_spacing,
    point_components,
    stray_points,
)


@dataclass(frozen=True)
class PartitionParams:
    """The partition actually used for one instance.

    cells : cells per direction (along, cross 1, cross 2) of the element frame
    cell_size : cell edge per direction, metres
    overlap : overlap between neighbouring cells, metres (all directions)
    spacing : point spacing, metres (median nearest-neighbour distance)
    thickness : element thickness estimated from its cross-section, metres
    profile_closed : False when the cross-section outline was open (missing faces) and its
        convex hull was used for the thickness
    completeness : share of the cells along the element that hold points
    largest_gap : longest stretch along the element without points, metres
    breaks : positions along the element (frame coordinate, metres) where its section
        changes (a pier cap on its shaft); cell boundaries are placed there
    steps : per break, +1 where the section beyond it (greater frame coordinate) is wider,
        -1 where it is narrower, 0 where the change is gradual (breaks in neighbouring
        slices). At a step (+1 or -1) the cells do not overlap across the break and the
        narrower part is extended into the wider one instead, so no hull spans the step
        and fills in a cone under the wider part.
    hulls : cells that gave a hull; skipped : cells with too few or coplanar points
    stray : points removed as stray before the hulls
    components : separate clusters of points meshed (each on its own, then united);
        more than 1 only when the instance's points are scattered (a labeling error)
    dropped : points left out as isolated specks (clusters of too few points)
    source : "auto" or "given" (cells and overlap passed by the caller)
    """

    cells: tuple[int, int, int]
    cell_size: tuple[float, float, float]
    overlap: float
    spacing: float
    thickness: float
    profile_closed: bool
    completeness: float
    largest_gap: float
    breaks: tuple[float, ...] = ()
    steps: tuple[int, ...] = ()
    hulls: int = 0
    skipped: int = 0
    stray: int = 0
    components: int = 1
    dropped: int = 0
    source: str = "auto"

    def to_dict(self) -> dict:
        return asdict(self)


def thickness_of_profile(cross: np.ndarray, pixel: float, closed_share: float) -> tuple[float, bool]:
    """Thickness (metres) of the element's cross-section and whether its outline is closed.

    cross : (N, 2) float64, metres, the two cross coordinates of the element frame.
    The points are rasterised at ``pixel``, the outline is closed and filled; twice the
    largest inscribed radius is the thickness. An outline whose fill covers less than
    ``closed_share`` of its convex hull is open (a face was not seen): the hull is used.
    """
    lo = cross.min(axis=0) - 2 * pixel
    size = np.ceil((cross.max(axis=0) + 2 * pixel - lo) / pixel).astype(int) + 1
    if size.max() > 4000:
        pixel = float((cross.max(axis=0) - cross.min(axis=0)).max() / 3000)
        lo = cross.min(axis=0) - 2 * pixel
        size = np.ceil((cross.max(axis=0) + 2 * pixel - lo) / pixel).astype(int) + 1
    image = np.zeros((size[1], size[0]), dtype=np.uint8)
    col, row = np.floor((cross - lo) / pixel).astype(int).T
    image[row, col] = 255
    image = cv2.morphologyEx(image, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(image, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(image)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    hull = np.zeros_like(image)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.vstack(contours)), 255)
    closed = np.count_nonzero(filled) >= closed_share * np.count_nonzero(hull)
    mask = filled if closed else hull
    radius = cv2.distanceTransform(mask, cv2.DIST_L2, 5).max()
    return float(2 * radius * pixel), bool(closed)


def _axis_curvature(frame: ElementFrame, along: np.ndarray) -> float:
    """Largest plan curvature (1/m) of the bridge axis over the element's stations."""
    if frame.kind != "axis":
        return 0.0
    s = np.linspace(along.min(), along.max(), 64)
    tangent = frame.axis.tangent(s)
    angle = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
    if len(s) < 2 or s[-1] - s[0] <= 0:
        return 0.0
    return float(np.abs(np.gradient(angle, s)).max())


def choose_partition(
    local: np.ndarray,
    spacing: float,
    config: MeshConfig,
    curvature: float = 0.0,
) -> PartitionParams:
    """Cells per direction and overlap for points ``local`` (N, 3) in the element frame.

    Across the element, cells are about as wide as the element is thick, so each cell holds
    opposite faces and its hull is solid, yet a concave (L, T) section is not filled in.
    Along it, cells are ``along_share`` of that, and short enough that a chord of a curved
    axis stays within ``curvature_tolerance``. ``config.partition.cells`` and
    ``config.partition.overlap`` override.
    """
    extent = local.max(axis=0) - local.min(axis=0)
    minimum = config.partition.min_cell_spacings * spacing
    thickness, closed = thickness_of_profile(
        local[:, 1:], config.partition.profile_spacings * spacing, config.partition.closed_profile_share
    )
    source = "auto"
    cells, overlap = config.partition.cells, config.partition.overlap
    if cells is None:
        cross = max(thickness, minimum)
        along = max(min(config.partition.along_share * cross, config.partition.max_along_cell), minimum)
        if curvature > 0:
            along = min(along, max(np.sqrt(8 * config.partition.curvature_tolerance / curvature), minimum))
        n = [
            int(np.clip(np.ceil(extent[0] / along), 1, config.partition.max_cells_along)),
            int(np.clip(np.round(extent[1] / cross), 1, config.partition.max_cells_cross)),
            int(np.clip(np.round(extent[2] / cross), 1, config.partition.max_cells_cross)),
        ]
        # a sparsely seen element (a bearing of a few dozen points) gets fewer, larger
        # cells: a cell of a handful of points gives a flat hull or none
        budget = max(1, len(local) // config.partition.points_per_cell)
        while n[0] * n[1] * n[2] > budget:
            k = int(np.argmax(n))
            n[k] = max(1, int(np.ceil(n[k] / 2)))
    else:
        source = "given"
        n = [int(c) for c in cells]
    if overlap is None:
        overlap = config.partition.overlap_spacings * spacing
    else:
        source = "given"
    size = tuple(float(max(e, 1e-9) / k) for e, k in zip(extent, n))
    occupied, gap = _along_occupancy(local[:, 0], n[0], size[0])
    breaks, steps = section_breaks(local, spacing, config) if source == "auto" else ((), ())
    return PartitionParams(
        cells=tuple(n),
        cell_size=size,
        overlap=float(overlap),
        spacing=float(spacing),
        thickness=thickness,
        profile_closed=closed,
        completeness=float(occupied.mean()),
        largest_gap=gap,
        breaks=breaks,
        steps=steps,
        source=source,
    )


def section_breaks(local: np.ndarray, spacing: float, config: MeshConfig) -> tuple[tuple[float, ...], tuple[int, ...]]:
    """Positions along the element where its cross-section changes size (metres), and
    per position the kind of change (see :class:`PartitionParams` ``steps``).

    The element is cut into slices ``break_slice_spacings`` spacings thick; a slice whose
    robust width (1st to 99th percentile) in either cross direction differs from the
    previous slice's by more than ``break_share`` of it (and by more than three spacings)
    starts a new section. Hulls across such a step would fill in a cone. The break is put
    one spacing inside the narrower part from the step's face (:func:`_step_face`), so
    neither part's cell holds much of the other.
    """
    width = config.partition.break_slice_spacings * spacing
    along = local[:, 0]
    lo = along.min()
    index = ((along - lo) / width).astype(int)
    order = np.argsort(index, kind="stable")
    counts = np.bincount(index)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    previous, found = None, []
    for k in np.flatnonzero(counts >= config.partition.min_cell_points):
        cross = local[order[bounds[k] : bounds[k + 1]], 1:]
        low, high = np.quantile(cross, 0.01, axis=0), np.quantile(cross, 0.99, axis=0)
        size = high - low
        if previous is not None:
            change = np.abs(size - previous[0])
            if np.any((change > config.partition.break_share * np.maximum(size, previous[0])) & (change > 3 * spacing)):
                grows = float(np.prod(size)) > float(np.prod(previous[0]))
                face = _step_face(local, order, bounds, k, previous, (low, high), grows, spacing, width)
                found.append((face, 1 if grows else -1))
        previous = (size, low, high, k)
    found = _one_face_per_step(sorted(found), width / 2)[: config.partition.max_cells_along]
    positions = [f[0] for f in found]
    steps = []
    if len(local) < config.partition.step_min_points:  # too few points to place a step's face
        return tuple(positions), tuple(0 for _ in positions)
    for i, (position, step) in enumerate(found):
        near = [abs(position - q) < config.partition.step_isolation_slices * width for j, q in enumerate(positions) if j != i]
        steps.append(0 if any(near) else step)
    return tuple(positions), tuple(steps)


def _one_face_per_step(found: list[tuple[float, int]], tolerance: float) -> list[tuple[float, int]]:
    """Changes ``found`` (position in metres, +1/-1, sorted) with those of the same sign
    whose faces lie within ``tolerance`` metres of the previous one merged into one.

    A step whose face lies near a slice boundary is seen from two neighbouring slices (the
    first holds part of the wider section, the next all of it); both place the face at the
    same position, and left as two changes they would count as a gradual taper. The face
    kept is the one nearer the narrower part.
    """
    merged: list[tuple[float, int]] = []
    for position, step in found:
        if merged and merged[-1][1] == step and position - merged[-1][0] < tolerance:
            if step < 0:  # shrinking: the narrower part lies beyond, keep the farther face
                merged[-1] = (position, step)
            continue
        merged.append((position, step))
    return merged


def _step_face(local, order, bounds, k, previous, current, grows, spacing, width) -> float:
    """Where the step between slice ``k`` and the previous slice lies along the element,
    moved one spacing into the narrower part, metres.

    The step's face is where points begin to lie outside the narrower slice's cross range
    (1st to 99th percentile, two spacings of margin): the lowest such point of the two
    slices from ``k`` on when the section grows, the highest of the two slices up to the
    previous one when it shrinks. Falls back to half a slice into the narrower part.
    """
    _, low, high, k_before = previous
    if grows:
        narrow_low, narrow_high = low, high
        ks = range(k, min(k + 2, len(bounds) - 1))
    else:
        narrow_low, narrow_high = current
        ks = range(max(k_before - 1, 0), k_before + 1)
    members = np.concatenate([order[bounds[j] : bounds[j + 1]] for j in ks])
    cross = local[members, 1:]
    outside = np.any((cross < narrow_low - 2 * spacing) | (cross > narrow_high + 2 * spacing), axis=1)
    lo = local[:, 0].min()
    if not outside.any():
        return float(lo + ((k - 0.5) if grows else (k + 0.5)) * width)
    along = local[members[outside], 0]
    # a few noisy points do not make a face: the 2nd percentile of those outside
    if grows:
        return float(np.quantile(along, 0.02) - spacing)
    return float(np.quantile(along, 0.98) + spacing)


def along_edges(lo: float, params: PartitionParams, minimum: float) -> np.ndarray:
    """(E,) increasing cell boundaries along the element: uniform, plus the section breaks
    (uniform boundaries closer than ``minimum`` / 2 to a break are dropped)."""
    n, size = params.cells[0], params.cell_size[0]
    uniform = lo + size * np.arange(n + 1)
    if not params.breaks:
        return uniform
    breaks = np.asarray(params.breaks)
    inner = uniform[1:-1]
    keep = np.abs(inner[:, None] - breaks[None, :]).min(axis=1) >= 0.5 * minimum
    return np.unique(np.concatenate([uniform[:1], inner[keep], breaks, uniform[-1:]]))


def _along_occupancy(along: np.ndarray, count: int, size: float) -> tuple[np.ndarray, float]:
    """(count,) bool occupied along-cells and the longest empty stretch, metres."""
    index = np.clip(((along - along.min()) / size).astype(int), 0, count - 1)
    occupied = np.zeros(count, dtype=bool)
    occupied[index] = True
    ordered = np.sort(along)
    gap = float(np.diff(ordered).max()) if len(ordered) > 1 else 0.0
    return occupied, gap


def partition_cells(local: np.ndarray, params: PartitionParams, reach: float = 0.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """The points of each non-empty cell: (indices into ``local``, (M, 3) added points in
    the element frame).

    local : (N, 3) float64 element-frame coordinates. Cells along the element that hold no
    points are dropped and the cell before them reaches across the gap to the next
    occupied cell, so a gap in the scan is bridged rather than left open. At a step of
    the section (``params.steps``) cells do not overlap across the break; the cell on the
    narrower side gets copies of its points next to the break moved to ``overlap`` beyond
    the wider part's first points, so its hull reaches into the wider part's hull;
    ``reach`` (metres) is how far from the break those points lie.
    """
    lo = local.min(axis=0)
    n, size, overlap = params.cells, params.cell_size, params.overlap
    edges = along_edges(lo[0], params, 2 * overlap)
    bins = np.clip(np.searchsorted(edges, local[:, 0], side="right") - 1, 0, len(edges) - 2)
    occupied = np.flatnonzero(np.bincount(bins, minlength=len(edges) - 1) > 0)
    starts = edges[occupied]
    ends = np.append(starts[1:], edges[-1])
    order = np.argsort(local[:, 0], kind="stable")
    along = local[order, 0]
    step_at = {float(b): int(k) for b, k in zip(params.breaks, params.steps) if k != 0}
    cells = []
    for start, end in zip(starts, ends):
        below, above = step_at.get(float(start), 0), step_at.get(float(end), 0)
        a = int(np.searchsorted(along, start if below else start - overlap))
        b = int(np.searchsorted(along, end if above else end + overlap))
        after = np.searchsorted(along, end)  # across a gap: reach the first points beyond it
        if not above and after < len(along):
            b = max(b, int(np.searchsorted(along, along[after] + overlap, side="right")))
        members = order[a:b]
        sub = local[members]
        # narrower side of a step: where its points are copied to, along the element
        target = None
        if above == 1 and after < len(along):  # wider beyond the end
            target, near = along[after] + overlap, sub[:, 0] >= end - reach
        elif below == -1 and a > 0:  # wider before the start
            target, near = along[a - 1] - overlap, sub[:, 0] <= start + reach
        for j in range(n[1]):
            t0 = lo[1] + j * size[1]
            in_j = (sub[:, 1] >= t0 - overlap) & (sub[:, 1] <= t0 + size[1] + overlap)
            for k in range(n[2]):
                h0 = lo[2] + k * size[2]
                in_k = in_j & (sub[:, 2] >= h0 - overlap) & (sub[:, 2] <= h0 + size[2] + overlap)
                if in_k.any():
                    extra = np.empty((0, 3))
                    if target is not None:
                        extra = sub[in_k & near].copy()
                        extra[:, 0] = target
                    cells.append((members[in_k], extra))
    return cells


def clean_points(xyz: np.ndarray, config: MeshConfig, spacing: float = 0.0) -> tuple[np.ndarray, int]:
    """Stray points removed and noisy points pulled onto their surface; (M, 3), removed.

    spacing : point spacing, metres; with it, a suspect point with ``outlier_support``
    neighbours within ``outlier_support_spacings`` spacings is kept (0 = no such rescue).
    Fewer than ``denoise_min_points`` points are not moved: their neighbourhoods reach
    across faces, so their local planes are wrong.
    """
    if len(xyz) < config.clean.outlier_min_points:  # too few for a statistical test
        stray = np.zeros(len(xyz), dtype=bool)
    else:
        stray = stray_points(
            xyz, config.clean.outlier_neighbours, config.clean.outlier_std, config.clean.outlier_support,
            config.clean.outlier_support_spacings * spacing,
        )
    kept = xyz[~stray]
    if len(kept) < config.clean.denoise_min_points:
        return kept, int(stray.sum())
    return denoise_to_planes(kept, config.clean.denoise_neighbours, config.clean.planarity), int(stray.sum())


def _cell_hulls(shifted: np.ndarray, local: np.ndarray, params: PartitionParams, config: MeshConfig, frame, centre):
    """Hulls of the cells, cells skipped, and points in flat cells (hull filling less than
    ``flat_fill`` of its cell). ``shifted`` are the points minus ``centre``; points added at
    steps are mapped from ``frame`` likewise."""
    import manifold3d

    cell_volume = float(np.prod(params.cell_size))
    # an instance of fewer than min_cell_points points (a bearing seen by a handful) is
    # one cell: all its points must then be in it
    minimum = max(4, min(config.partition.min_cell_points, len(local)))
    hulls, skipped, flat_points = [], 0, 0
    reach = config.partition.break_slice_spacings * params.spacing  # one slice of the break search
    for members, extra in partition_cells(local, params, reach):
        if len(members) < minimum:
            skipped += 1
            continue
        points = shifted[members]
        if len(extra):
            points = np.vstack([points, frame.from_local(extra) - centre])
        hull = manifold3d.Manifold.hull_points(points)
        if hull.is_empty():
            skipped += 1
            flat_points += len(members)
            continue
        if hull.volume() < config.partition.flat_fill * cell_volume:
            flat_points += len(members)
        hulls.append(hull)
    return hulls, skipped, flat_points


def check_instance_points(xyz: np.ndarray, what: str) -> None:
    """Raise :class:`MeshError` for fewer than 4 points, NaN coordinates or a flat set."""
    if len(xyz) < 4:
        raise MeshError(f"{what}: only {len(xyz)} point(s); a closed mesh needs at least 4")
    if not np.isfinite(xyz).all():
        raise MeshError(f"{what}: NaN or infinite coordinates; remove them before meshing")
    d = xyz - xyz.mean(axis=0)
    values = np.linalg.eigvalsh(np.einsum("ni,nj->ij", d, d) / len(xyz))
    if values[0] <= 1e-12 * max(values[-1], 1e-300) or np.sqrt(max(values[0], 0)) < 1e-6:
        raise MeshError(f"{what}: all points lie on a plane (or a line); a solid cannot be meshed")


def split_components(xyz: np.ndarray, spacing: float, config: MeshConfig) -> tuple[list[np.ndarray], int, bool]:
    """The clusters of an instance's points to mesh, points dropped, and whether the
    clusters are meshed apart.

    xyz : (N, 3) float64, metres; spacing : point spacing, metres. Points closer than
    ``component_gap_spacings`` spacings are one cluster (:func:`point_components`). A
    cluster within ``component_apart`` times the largest cluster's size (its bounding box
    diagonal) of it belongs to it: a scan gap, or faces of a small element seen apart (two
    sides of a bearing), which the partition bridges. Farther clusters are points of other
    elements (a labeling error): meshed apart when they hold at least
    ``component_min_points`` points and ``component_min_share`` of the instance, so the
    common hull is not mostly air, and dropped as isolated specks otherwise.
    Returns index arrays into ``xyz``, the largest group first.
    """
    if len(xyz) < 8:
        return [np.arange(len(xyz))], 0, False
    label = point_components(xyz, config.clean.component_gap_spacings * spacing)
    sizes = np.bincount(label)
    if len(sizes) == 1:
        return [np.arange(len(xyz))], 0, False
    order = np.argsort(-sizes)
    main = np.flatnonzero(label == order[0])
    tree = cKDTree(xyz[main])
    reach = config.clean.component_apart * float(np.linalg.norm(np.ptp(xyz[main], axis=0)))
    floor = max(config.clean.component_min_points, config.clean.component_min_share * len(xyz))
    joined, alone, dropped = [main], [], 0
    for k in order[1:]:
        part = np.flatnonzero(label == k)
        if float(tree.query(xyz[part], k=1, workers=-1)[0].min()) <= reach:
            joined.append(part)  # a scan gap, or faces of a small element seen apart
        elif len(part) >= floor:
            alone.append(part)  # points of another element: meshed on their own
        else:
            dropped += len(part)  # an isolated speck
    groups = [np.sort(np.concatenate(joined)), *alone]
    return groups, dropped, len(groups) > 1


def partition_mesh(
    xyz: np.ndarray,
    frame: ElementFrame,
    class_name: str,
    instance: int,
    config: MeshConfig = MeshConfig(),
) -> tuple[ElementMesh, PartitionParams]:
    """One closed, watertight mesh of the points ``xyz`` (N, 3), metres, project CRS.

    frame : the element's frame (:func:`bridgetwin.mesh.frames.element_frame`)
    config.partition.cells, config.partition.overlap : override the automatic choice
        (cells per direction, metres)
    Points scattered in separate clusters (:func:`split_components`) are meshed cluster
    by cluster and united (a flat cluster, one face seen alone, as a plate one spacing
    thick); isolated specks are dropped (``dropped`` in the parameters).
    Raises :class:`MeshError` when the points cannot give a solid.
    """
    import manifold3d

    what = f"{class_name}_{instance}"
    check_instance_points(xyz, what)
    spacing = estimate_spacing(xyz, config.clean.spacing_sample)
    parts, dropped, apart = split_components(xyz, spacing, config)
    if config.partition.cells is not None or config.partition.overlap is not None or len(parts[0]) < 4:
        parts, dropped, apart = [np.arange(len(xyz))], 0, False  # the caller's partition, as given
    if not apart:
        points = xyz[parts[0]]
        own_frame = _own_frame(frame, points, len(xyz))
        solid, centre, params = _partition_solid(points, spacing, own_frame, what, config)
        params = PartitionParams(**{**params.to_dict(), "dropped": dropped})
    else:
        solids, centre, params = [], None, None
        for part in parts:
            points = xyz[part]
            try:
                solid, own_centre, own = _partition_solid(
                    points, spacing, _own_frame(frame, points, len(xyz)), what, config
                )
            except MeshError:  # one flat face seen alone: a plate one spacing thick
                solid, own_centre = _plate(points, spacing)
                own = None
                if solid is None:  # a line or a few points: a speck after all
                    dropped += len(part)
                    continue
            params = own if params is None else params
            centre = own_centre if centre is None else centre
            solids.append(solid.translate(tuple(float(v) for v in own_centre - centre)))
        if not solids:
            raise MeshError(f"{what}: none of its {len(parts)} separate point clusters gives a solid")
        if params is None:  # every cluster a plate
            params = PartitionParams((1, 1, 1), (0.0, 0.0, 0.0), 0.0, float(spacing), float(spacing), False, 1.0, 0.0)
        solid = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add)
        params = PartitionParams(**{**params.to_dict(), "components": len(solids), "dropped": dropped})
    vertices, faces = manifold_to_arrays(solid)
    return ElementMesh(vertices + centre, faces, class_name, instance), params


def _plate(xyz: np.ndarray, spacing: float):
    """A flat cluster (N, 3) as a plate one ``spacing`` thick around its best-fit plane:
    (manifold3d.Manifold around ``centre``, centre), or (None, None) for a line or fewer
    than 3 points."""
    import manifold3d

    if len(xyz) < 3:
        return None, None
    centre = xyz.mean(axis=0)
    d = xyz - centre
    values, vectors = np.linalg.eigh(np.einsum("ni,nj->ij", d, d) / len(xyz))
    if values[1] <= 1e-12 * max(values[2], 1e-300):
        return None, None
    offset = 0.5 * spacing * vectors[:, 0]
    solid = manifold3d.Manifold.hull_points(np.vstack([d + offset, d - offset]))
    return (None, None) if solid.is_empty() else (solid, centre)


def _own_frame(frame: ElementFrame, points: np.ndarray, total: int) -> ElementFrame:
    """The frame of a cluster: the instance's axis frame, or the cluster's own principal
    axes when the instance's were skewed by points now left out."""
    return frame if frame.kind == "axis" or len(points) == total else pca_frame(points)


def _partition_solid(xyz, spacing, frame, what, config):
    """The union of the cell hulls of one cluster of points: (manifold3d.Manifold around
    ``centre``, centre (3,) metres, :class:`PartitionParams`)."""
    import manifold3d

    check_instance_points(xyz, what)
    clean, stray = clean_points(xyz, config, spacing)
    if len(clean) < 4:
        raise MeshError(f"{what}: fewer than 4 points left after removing stray points")
    local = frame.to_local(clean)
    params = choose_partition(local, spacing, config, _axis_curvature(frame, local[:, 0]))
    centre = clean.mean(axis=0)
    shifted = clean - centre
    while True:
        hulls, skipped, flat_points = _cell_hulls(shifted, local, params, config, frame, centre)
        n = params.cells
        # cells holding a single face (the opposite one was not seen) give flat hulls:
        # the partition is too fine across the element for this data; coarsen it
        if params.source == "given" or flat_points <= config.partition.flat_share * len(clean) or max(n) == 1:
            break
        if max(n[1:]) == 1:  # then along: a small element seen on few sides (a bearing)
            coarser = (max(n[0] // 2, 1), 1, 1)
        elif n[1] >= n[2]:
            coarser = (n[0], n[1] - 1, n[2])
        else:
            coarser = (n[0], n[1], n[2] - 1)
        size = tuple(float(params.cell_size[k] * n[k] / coarser[k]) for k in range(3))
        params = PartitionParams(**{**params.to_dict(), "cells": coarser, "cell_size": size})
    if not hulls and params.source == "auto" and params.cells != (1, 1, 1):
        # too few points for any cell of this partition: one hull of all the points
        one = (1, 1, 1)
        size = tuple(float(params.cell_size[k] * params.cells[k]) for k in range(3))
        params = PartitionParams(**{**params.to_dict(), "cells": one, "cell_size": size})
        hulls, skipped, flat_points = _cell_hulls(shifted, local, params, config, frame, centre)
    if not hulls:
        raise MeshError(
            f"{what}: no cell holds {config.partition.min_cell_points} non-coplanar points with cells "
            f"{params.cells}; use fewer cells or a larger overlap"
        )
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    if union.is_empty() or union.status() != manifold3d.Error.NoError:
        raise MeshError(f"{what}: the union of the cell hulls is empty ({union.status()}); check the points")
    params = PartitionParams(**{**params.to_dict(), "hulls": len(hulls), "skipped": skipped, "stray": stray})
    return union, centre, params
