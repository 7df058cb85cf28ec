"""Simulated terrestrial laser scan of a synthetic bridge, with ground-truth labels.

A scan is made in four steps:

1. stations: scanner positions on the ground on both sides of the bridge, on the ground
   under the deck and on the deck, ``scanner_height`` above the surface they stand on
   (:func:`scan_stations`);
2. candidates: every element, every plant and the terrain near the bridge sampled on a
   jittered grid at the target spacing (:func:`sample_surface`);
3. visibility: each candidate is cast to the few nearest stations that face it (incidence
   below ``max_incidence_deg``) within ``max_range``; it is measured when the ray from the
   station reaches it before any other surface (Embree ray casting on one scene of all
   meshes). The inside of a box girder, faces hidden behind piers or guardrails and
   contact faces are never measured;
4. measurement: range noise ``noise_a + noise_b * range`` along the ray of the nearest
   station that sees the point, intensity from reflectance, incidence and range, then
   contiguous parts of chosen elements removed (``incomplete``).

Ray casting runs in a local frame (the project CRS minus a rounded origin), because
Embree works in float32 and bridge coordinates are large (~2.6e6 m).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.classes import DEFAULT_CLASSES, class_id
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import ElementMesh, PointCloud
from bridgetwin.synth.bridge import SynthBridge
from bridgetwin.synth.clutter import VEGETATION, plant_size, remove_parts, vegetation_meshes

GROUND = "ground"

#: Diffuse reflectance per class at the scanner's wavelength (near infrared), 0..1.
DEFAULT_REFLECTANCE: tuple[tuple[str, float], ...] = (
    ("box_girder", 0.55),
    ("pier", 0.55),
    ("abutment", 0.5),
    ("bearing", 0.35),
    ("guardrail", 0.7),
    ("road_divider", 0.6),
    ("pavement", 0.2),
    ("drain_pipe", 0.4),
    (GROUND, 0.3),
    (VEGETATION, 0.45),
)


#: metres; the scan's point spacing, from millions of points per span to a few per element
MIN_SPACING, MAX_SPACING = 0.01, 1.0


@dataclass(frozen=True)
class ScanConfig:
    """Everything a simulated scan depends on; all lengths in metres.

    Sampling
        spacing : target point spacing on every surface (the paper's scans: 0.05 m)
        jitter : random shift of each grid node, as a share of ``spacing``, in [0, 1)
    Stations (a row is switched off by a spacing of 0)
        ground_station_spacing : along the axis, for the two ground rows beside the bridge
        ground_offset : plan distance of the ground rows from the deck edge
        end_extension : the ground rows run this far beyond both bridge ends
        under_station_spacing : along the axis, for the ground row under the deck axis
        deck_station_spacing : along the axis, for the deck row (alternating lanes)
        scanner_height : height of the scanner centre above the ground or deck surface
        station_clearance : a station keeps this distance from every element; a station
            that cannot is moved along the axis by up to 3 steps of 2 m, else dropped
    Measurement (defaults after the RIEGL VZ-2000i: 5 mm at 100 m)
        noise_a : range noise sigma at zero range
        noise_b : range noise sigma growth per metre of range (m/m)
        max_range : points farther than this from every station are not measured (paper)
        max_incidence_deg : angle between surface normal and ray beyond which a surface is
            too grazing to measure
        occlusion_tolerance : a ray is blocked if it hits a surface more than this before
            the point
        stations_per_point : how many of the nearest facing stations a point is cast to
        station_candidates : nearest stations examined per point before the facing test
        reflectance : (class, reflectance in 0..1) pairs for the intensity; others 0.5
        intensity_range_scale : intensity falls off as exp(-range / this)
    Clutter
        ground_margin : terrain is scanned up to this plan distance from the bridge
        vegetation_per_100m : plants per 100 m of bridge length (both sides together)
        tree_share : share of plants that are trees, the rest bushes
        vegetation_clearance : plants keep this plan distance from elements and stations
        bush_radius, tree_height, crown_radius : (min, max) plant sizes
    Incompleteness
        incomplete : share of each chosen element's measured points removed, in [0, 1)
        incomplete_classes : classes whose instances lose parts
        incomplete_parts : number of separate parts removed per instance
        incomplete_mode : "run" (slabs along the element's longest axis) or "blob"
    Other
        seed : seed of the generator used when none is given
        crs : CRS written to the cloud when the bridge parameters carry none
        workers : threads for ray casting
        chunk : candidate points processed per batch
    """

    spacing: float = 0.05
    jitter: float = 0.25
    ground_station_spacing: float = 30.0
    ground_offset: float = 10.0
    end_extension: float = 15.0
    under_station_spacing: float = 30.0
    deck_station_spacing: float = 30.0
    scanner_height: float = 1.6
    station_clearance: float = 1.0
    noise_a: float = 0.002
    noise_b: float = 0.00003
    max_range: float = 300.0
    max_incidence_deg: float = 85.0
    occlusion_tolerance: float = 0.005
    stations_per_point: int = 4
    station_candidates: int = 12
    reflectance: tuple[tuple[str, float], ...] = DEFAULT_REFLECTANCE
    intensity_range_scale: float = 500.0
    ground_margin: float = 10.0
    vegetation_per_100m: float = 6.0
    tree_share: float = 0.4
    vegetation_clearance: float = 1.5
    bush_radius: tuple[float, float] = (0.5, 1.5)
    tree_height: tuple[float, float] = (4.0, 10.0)
    crown_radius: tuple[float, float] = (1.5, 3.0)
    incomplete: float = 0.0
    incomplete_classes: tuple[str, ...] = ("road_divider", "pavement", "bearing", "abutment")
    incomplete_parts: int = 1
    incomplete_mode: str = "run"
    seed: int = 0
    crs: str | None = "EPSG:2056"
    workers: int = 2
    chunk: int = 400_000

    def __post_init__(self) -> None:
        if not MIN_SPACING <= self.spacing <= MAX_SPACING:
            raise ParameterError(
                f"scan config: spacing must be from {MIN_SPACING:g} to {MAX_SPACING:g} m, got {self.spacing} "
                "(finer would take more points than memory holds, coarser leaves no point on the bridge)"
            )
        positive = ("scanner_height", "max_range", "occlusion_tolerance",
                    "intensity_range_scale")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ParameterError(f"scan config: {name} must be > 0, got {getattr(self, name)}")
        not_negative = ("ground_station_spacing", "ground_offset", "end_extension",
                        "under_station_spacing", "deck_station_spacing", "station_clearance",
                        "noise_a", "noise_b", "ground_margin", "vegetation_per_100m", "vegetation_clearance")
        for name in not_negative:
            if not getattr(self, name) >= 0:
                raise ParameterError(f"scan config: {name} must be >= 0, got {getattr(self, name)}")
        if self.ground_station_spacing == self.under_station_spacing == self.deck_station_spacing == 0:
            raise ParameterError("scan config: every station row is off; give a station spacing > 0")
        if not 0 <= self.jitter < 1:
            raise ParameterError(f"scan config: jitter must be in [0, 1), got {self.jitter}")
        if not 0 < self.max_incidence_deg < 90:
            raise ParameterError(
                f"scan config: max_incidence_deg must be in (0, 90), got {self.max_incidence_deg}"
            )
        if not 0 <= self.tree_share <= 1:
            raise ParameterError(f"scan config: tree_share must be in [0, 1], got {self.tree_share}")
        if not 0 <= self.incomplete < 1:
            raise ParameterError(f"scan config: incomplete must be in [0, 1), got {self.incomplete}")
        if self.incomplete_parts < 1:
            raise ParameterError(f"scan config: incomplete_parts must be >= 1, got {self.incomplete_parts}")
        if self.incomplete_mode not in ("run", "blob"):
            raise ParameterError(
                f"scan config: incomplete_mode must be 'run' or 'blob', got {self.incomplete_mode!r}"
            )
        if self.stations_per_point < 1 or self.station_candidates < self.stations_per_point:
            raise ParameterError(
                "scan config: need 1 <= stations_per_point <= station_candidates, got "
                f"{self.stations_per_point} and {self.station_candidates}"
            )
        if self.workers < 1 or self.chunk < 1000:
            raise ParameterError("scan config: workers must be >= 1 and chunk >= 1000")
        for name in ("bush_radius", "tree_height", "crown_radius"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ParameterError(f"scan config: {name} must be (min, max) with 0 < min <= max")
        for name, value in self.reflectance:
            if not 0 <= value <= 1:
                raise ParameterError(f"scan config: reflectance of {name} must be in [0, 1]")

    def sigma(self, distance: np.ndarray) -> np.ndarray:
        """Range noise standard deviation (metres) at ``distance`` (metres)."""
        return self.noise_a + self.noise_b * np.asarray(distance, dtype=np.float64)


# --- surface sampling -------------------------------------------------------------------


def sample_surface(
    vertices: np.ndarray,
    faces: np.ndarray,
    spacing: float,
    rng: np.random.Generator,
    jitter: float = 0.25,
    max_nodes: int = 4_000_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Points on a triangle mesh on a jittered grid, ``1 / spacing**2`` points per m².

    Each triangle gets its own square grid, aligned with its longest edge and shifted by a
    random offset, so the expected count is its area / spacing²; each node then moves by up
    to ``jitter * spacing / 2`` in the plane.

    vertices : (V, 3) float64, metres; faces : (F, 3) int64
    spacing : grid step, metres, > 0
    Returns points (N, 3) float64 in the frame of ``vertices`` and face (N,) int64, the
    triangle each point lies on.
    """
    if not spacing > 0:
        raise ParameterError(f"sample_surface: spacing must be > 0 metres, got {spacing}")
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    tri = vertices[faces]
    edges = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], axis=1)
    lengths = np.sqrt(np.einsum("fkj,fkj->fk", edges, edges))
    longest = lengths.argmax(axis=1)
    rows = np.arange(len(tri))
    a = tri[rows, longest]
    b = tri[rows, (longest + 1) % 3]
    c = tri[rows, (longest + 2) % 3]
    length = lengths[rows, longest]
    u = (b - a) / np.maximum(length, 1e-300)[:, None]
    w = c - a
    cu = np.einsum("fj,fj->f", w, u)
    across = w - cu[:, None] * u
    height = np.sqrt(np.einsum("fj,fj->f", across, across))
    usable = (length > 0) & (height > 1e-9 * max(float(length.max()), 1.0))
    v = across / np.where(usable, height, 1.0)[:, None]
    offset = rng.uniform(0.0, spacing, (len(tri), 2))
    # grid rows (constant y) of each triangle, then the nodes of each row inside it
    nv = np.where(usable & (height > offset[:, 1]), np.floor((height - offset[:, 1]) / spacing) + 1, 0)
    nv = nv.astype(np.int64)
    row_owner = np.repeat(np.arange(len(tri)), nv)
    row_y = offset[row_owner, 1] + spacing * (
        np.arange(len(row_owner)) - np.repeat(np.cumsum(nv) - nv, nv)
    )
    h, l, q = height[row_owner], length[row_owner], cu[row_owner]
    x_low = row_y * q / h
    x_high = l - row_y * (l - q) / h
    first = np.ceil((x_low - offset[row_owner, 0]) / spacing).astype(np.int64)
    last = np.floor((x_high - offset[row_owner, 0]) / spacing).astype(np.int64)
    counts = np.maximum(last - first + 1, 0)
    points, owners = [], []
    # batches of whole rows holding about ``max_nodes`` grid nodes each
    batch = np.cumsum(counts) // max_nodes
    for rows in np.split(np.arange(len(row_owner)), np.flatnonzero(np.diff(batch)) + 1):
        if len(rows) == 0 or counts[rows].sum() == 0:
            continue
        row = np.repeat(rows, counts[rows])
        start = np.repeat(np.cumsum(counts[rows]) - counts[rows], counts[rows])
        step = first[row] + np.arange(len(row)) - start
        owner = row_owner[row]
        shake = rng.uniform(-0.5 * jitter * spacing, 0.5 * jitter * spacing, (len(row), 2))
        x = offset[owner, 0] + step * spacing + shake[:, 0]
        y = row_y[row] + shake[:, 1]
        if jitter > 0:  # a shaken node may leave its triangle
            h, l, q = height[owner], length[owner], cu[owner]
            inside = (y >= 0) & (x * h - y * q >= 0) & ((l - x) * h - y * (l - q) >= 0)
            owner, x, y = owner[inside], x[inside], y[inside]
        points.append(a[owner] + x[:, None] * u[owner] + y[:, None] * v[owner])
        owners.append(owner)
    if not points:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(points), np.concatenate(owners)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 unit normals; counter-clockwise faces point outwards."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.sqrt(np.einsum("fj,fj->f", normal, normal))
    return normal / np.maximum(norm, 1e-300)[:, None]


# --- ray casting ------------------------------------------------------------------------


class RayScene:
    """Every mesh of a scene in one Embree scene, in a local frame (float32).

    vertices : (V, 3) float64, metres, local frame; faces : (F, 3) int64
    workers : threads casting rays in parallel (Embree releases the GIL)
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, workers: int = 2) -> None:
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError as error:  # pragma: no cover - embreex is a dependency
            raise ImportError(
                "simulated scans need Embree ray casting: pip install embreex"
            ) from error
        self._vertices = np.ascontiguousarray(vertices, dtype=np.float32)
        self._faces = np.ascontiguousarray(faces, dtype=np.int32)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene, vertices=self._vertices, indices=self._faces)
        self.workers = workers

    def _parallel(self, function, count: int, threads: int):
        if threads == 1 or count < 50_000:
            return function(0, count)
        bounds = np.linspace(0, count, threads + 1).astype(np.int64)
        return np.concatenate(map_threads(function, threads, bounds[:-1], bounds[1:]))

    def blocked(
        self, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray, threads: int | None = None
    ) -> np.ndarray:
        """(N,) bool: whether each ray hits any surface within its length.

        origins, directions : (N, 3) local frame, directions unit; lengths : (N,) metres
        threads : threads to split the rays over; ``workers`` when None
        """
        origins = np.ascontiguousarray(origins, dtype=np.float32)
        directions = np.ascontiguousarray(directions, dtype=np.float32)
        lengths = np.ascontiguousarray(lengths, dtype=np.float32)

        def run(start, stop):
            hit = self._scene.run(origins[start:stop], directions[start:stop], dists=lengths[start:stop])
            return np.asarray(hit) != -1

        return self._parallel(run, len(origins), threads or self.workers)

    def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) float64 to the first surface along each ray (inf where none) and
        the triangle hit (N,) int64 (-1 where none)."""
        origins = np.ascontiguousarray(origins, dtype=np.float32)
        directions = np.ascontiguousarray(directions, dtype=np.float32)
        if len(origins) == 0:
            return np.zeros(0), np.zeros(0, dtype=np.int64)
        result = self._scene.run(origins, directions, output=1)
        triangle = np.asarray(result["primID"], dtype=np.int64)
        far = np.asarray(result["tfar"], dtype=np.float64)
        return np.where(triangle == -1, np.inf, far), triangle

    def distance(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(N,) float64 distance to the first surface along each ray; inf where none."""
        return self.first_hit(origins, directions)[0]

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: whether points lie inside a closed mesh of the scene (the first
        surface straight up is seen from its back)."""
        up = np.tile([0.0, 0.0, 1.0], (len(points), 1))
        _, triangle = self.first_hit(points, up)
        hit = triangle >= 0
        normals = face_normals(self._vertices.astype(np.float64), self._faces[triangle[hit]])
        result = np.zeros(len(points), dtype=bool)
        result[np.flatnonzero(hit)] = normals[:, 2] > 0
        return result


def map_threads(function, workers: int, *items) -> list:
    """``function`` over ``items`` (as :func:`map`) on ``workers`` threads, in order.
    Interrupted (Ctrl-C), it cancels the calls not started and waits for the running ones
    before the interrupt goes on, however often Ctrl-C is pressed again: unwinding while a
    thread still cast rays freed the ray scene under it (a segmentation fault instead of
    exit code 130)."""
    pool = ThreadPoolExecutor(workers)
    try:
        return list(pool.map(function, *items))
    finally:
        while True:
            try:
                pool.shutdown(wait=True, cancel_futures=True)
                break
            except KeyboardInterrupt:
                continue


def _scene_of(meshes: list[ElementMesh], origin: np.ndarray, workers: int) -> RayScene:
    vertices, faces, base = [], [], 0
    for mesh in meshes:
        vertices.append(mesh.vertices - origin)
        faces.append(mesh.faces + base)
        base += len(mesh.vertices)
    return RayScene(np.vstack(vertices), np.vstack(faces), workers)


# --- stations ---------------------------------------------------------------------------


class PlanDistance:
    """Plan distance to a set of points, looked up in a raster (fast for millions).

    points : (N, 2) float64, metres; reach : distances are exact to one ``cell`` up to this
    far; beyond it (and outside the raster) the distance is ``inf``.
    """

    def __init__(self, points: np.ndarray, reach: float, cell: float = 0.5) -> None:
        from scipy.ndimage import distance_transform_edt

        self.cell = cell
        self.low = points.min(axis=0) - reach - cell
        shape = np.ceil((points.max(axis=0) + reach + cell - self.low) / cell).astype(np.int64) + 1
        occupied = np.ones(shape, dtype=bool)
        index = np.floor((points - self.low) / cell).astype(np.int64)
        occupied[index[:, 0], index[:, 1]] = False
        self.distance = distance_transform_edt(occupied) * cell
        self.distance[self.distance > reach] = np.inf

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """(M,) float64 plan distance of points ``xy`` (M, 2), metres; inf beyond reach."""
        index = np.floor((np.asarray(xy) - self.low) / self.cell).astype(np.int64)
        inside = ((index >= 0) & (index < np.array(self.distance.shape))).all(axis=1)
        result = np.full(len(index), np.inf)
        result[inside] = self.distance[index[inside, 0], index[inside, 1]]
        return result


@dataclass(frozen=True, eq=False)
class _Site:
    """What the layout of stations and plants needs to know about a bridge (local frame)."""

    origin: np.ndarray
    frame: AxisFrame
    half_width: float
    top: float
    terrain: RayScene
    elements: RayScene
    solid: RayScene
    footprint: PlanDistance  # plan distance to the elements
    near: cKDTree  # 3D positions of element surface samples


def _site(bridge: SynthBridge, config: ScanConfig) -> _Site:
    elements = list(bridge.elements)
    if not elements:
        raise ParameterError("simulate_scan: the bridge has no elements to scan")
    corners = np.vstack([m.vertices for m in elements])
    origin = np.round((corners.min(axis=0) + corners.max(axis=0)) / 2)
    frame = axis_frame(bridge.alignment, step=1.0)
    half_width = float(np.abs(frame.to_sth(corners)[:, 1]).max())
    samples = [corners - origin]
    fixed = np.random.default_rng(0)  # stations must not depend on the scan's generator
    for mesh in elements:
        points, _ = sample_surface(mesh.vertices - origin, mesh.faces, 0.5, fixed, 0.0)
        samples.append(points)
    samples = np.vstack(samples)
    return _Site(
        origin=origin,
        frame=frame,
        half_width=half_width,
        top=float(corners[:, 2].max() - origin[2]) + 50.0,
        terrain=_scene_of([bridge.terrain], origin, config.workers),
        elements=_scene_of(elements, origin, config.workers),
        solid=_scene_of([*elements, bridge.terrain], origin, config.workers),
        footprint=PlanDistance(samples[:, :2], config.ground_margin + 10.0),
        near=cKDTree(samples),
    )


def _drop(scene: RayScene, xy: np.ndarray, top: float) -> np.ndarray:
    """(N,) height of the first surface below plan points ``xy`` (N, 2); NaN where none."""
    origins = np.column_stack([xy, np.full(len(xy), top)])
    down = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    depth = scene.distance(origins, down)
    return np.where(np.isfinite(depth), top - depth, np.nan)


def _rows(site: _Site, config: ScanConfig) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """(stations s, offsets t, on_deck) of each station row."""
    length = site.frame.length
    rows = []
    if config.ground_station_spacing > 0:
        s = np.arange(-config.end_extension, length + config.end_extension + 1e-9,
                      config.ground_station_spacing)
        for side in (-1.0, 1.0):
            rows.append((s, np.full(len(s), side * (site.half_width + config.ground_offset)), False))
    if config.under_station_spacing > 0:
        count = max(int(math.ceil(length / config.under_station_spacing)), 1)
        s = (np.arange(count) + 0.5) * length / count
        rows.append((s, np.zeros(count), False))
    if config.deck_station_spacing > 0:
        count = max(int(math.ceil(length / config.deck_station_spacing)), 1)
        s = (np.arange(count) + 0.5) * length / count
        lanes = np.where(np.arange(count) % 2 == 0, -0.5, 0.5) * site.half_width
        rows.append((s, lanes, True))
    return rows


def _place(site: _Site, s: np.ndarray, t: np.ndarray, on_deck: bool, config: ScanConfig) -> np.ndarray:
    """(N, 3) local scanner positions of a row; NaN rows where no clear place was found."""
    placed = np.full((len(s), 3), np.nan)
    shifts = (0.0, 2.0, -2.0, 4.0, -4.0, 6.0, -6.0)
    for shift in shifts:
        todo = np.flatnonzero(np.isnan(placed[:, 0]))
        if len(todo) == 0:
            break
        sth = np.column_stack([s[todo] + shift, t[todo], np.zeros(len(todo))])
        xy = site.frame.from_sth(sth)[:, :2] - site.origin[:2]
        ground = _drop(site.elements if on_deck else site.terrain, xy, site.top)
        ok = np.isfinite(ground)
        head = np.column_stack([xy, np.where(ok, ground, 0.0) + config.scanner_height])
        # the scanner stands on that surface (nothing between head and foot), outside
        # every element and clear of them
        down = np.tile([0.0, 0.0, -1.0], (len(head), 1))
        ok &= np.abs(site.solid.distance(head, down) - config.scanner_height) < 0.01
        ok &= ~site.elements.inside(head)
        ok &= site.near.query(head)[0] >= config.station_clearance
        if not on_deck:
            middle = head - np.array([0.0, 0.0, config.scanner_height / 2])
            ok &= site.near.query(middle)[0] >= config.station_clearance
        placed[todo[ok]] = head[ok]
    return placed


def _stations(site: _Site, config: ScanConfig) -> np.ndarray:
    placed = [_place(site, s, t, on_deck, config) for s, t, on_deck in _rows(site, config)]
    stations = np.vstack(placed)
    stations = stations[np.isfinite(stations[:, 0])]
    if len(stations) == 0:
        raise ParameterError(
            "scan config: no station found a clear place on the terrain or deck; "
            "check ground_offset and the station spacings"
        )
    return stations


def scan_stations(bridge: SynthBridge, config: ScanConfig | None = None) -> np.ndarray:
    """(S, 3) float64 scanner positions, metres, project CRS, in row order (ground left,
    ground right, under the deck, on the deck)."""
    config = config or ScanConfig()
    site = _site(bridge, config)
    return _stations(site, config) + site.origin


# --- clutter ----------------------------------------------------------------------------


def _vegetation(site: _Site, stations: np.ndarray, config: ScanConfig, rng: np.random.Generator):
    """Plants on the terrain beside the bridge, clear of elements and stations (CRS)."""
    length = site.frame.length
    count = int(round(config.vegetation_per_100m * (length + 2 * config.end_extension) / 100))
    if count == 0:
        return ()
    tries = 4 * count
    s = rng.uniform(-config.end_extension, length + config.end_extension, tries)
    side = np.where(rng.random(tries) < 0.5, -1.0, 1.0)
    away = rng.uniform(2.0, max(config.ground_margin, 2.5), tries)
    tree = rng.random(tries) < config.tree_share
    size = plant_size(tree, config.crown_radius, config.bush_radius)
    sth = np.column_stack([s, side * (site.half_width + away), np.zeros(tries)])
    xy = site.frame.from_sth(sth)[:, :2] - site.origin[:2]
    ground = _drop(site.terrain, xy, site.top)
    ok = np.isfinite(ground)
    ok &= site.footprint(xy) > size + config.vegetation_clearance
    ok &= cKDTree(stations[:, :2]).query(xy)[0] > size + config.vegetation_clearance
    chosen = np.flatnonzero(ok)
    # plants must not overlap each other either: greedy, in draw order
    kept: list[int] = []
    for index in chosen:
        if len(kept) == count:
            break
        if kept:
            gap = np.linalg.norm(xy[kept] - xy[index], axis=1) - size[kept] - size[index]
            if (gap < 0).any():
                continue
        kept.append(int(index))
    kept_index = np.array(kept, dtype=np.int64)
    sites = np.column_stack([xy[kept_index], ground[kept_index]]) + site.origin
    return vegetation_meshes(sites, tree[kept_index], rng, config.bush_radius,
                             config.tree_height, config.crown_radius)


# --- candidates and visibility ----------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Candidates:
    """Candidate points, local frame: xyz (N, 3) float64, normal (N, 3) float32,
    label (N,) uint8, instance (N,) int32."""

    xyz: np.ndarray
    normal: np.ndarray
    label: np.ndarray
    instance: np.ndarray


def _candidates(meshes, site: _Site, config: ScanConfig, classes, rng) -> tuple[_Candidates, dict]:
    xyz, normal, label, instance = [], [], [], []
    for mesh in meshes:
        vertices = mesh.vertices - site.origin
        faces = mesh.faces
        normals = face_normals(vertices, faces)
        is_ground = mesh.class_name == GROUND
        if is_ground:
            normals = np.where(normals[:, 2:3] < 0, -normals, normals)
            centre = vertices[faces].mean(axis=1)
            reach = np.linalg.norm(vertices[faces] - centre[:, None, :], axis=2).max(axis=1)
            faces_near = site.footprint(centre[:, :2]) - reach <= config.ground_margin
            faces = faces[faces_near]
            normals = normals[faces_near]
        points, owner = sample_surface(vertices, faces, config.spacing, rng, config.jitter)
        if is_ground and len(points):
            inside = site.footprint(points[:, :2]) <= config.ground_margin
            points, owner = points[inside], owner[inside]
        key, classes = class_id(classes, mesh.class_name)
        xyz.append(points)
        normal.append(normals[owner].astype(np.float32))
        label.append(np.full(len(points), key, dtype=np.uint8))
        instance.append(np.full(len(points), mesh.instance, dtype=np.int32))
    candidates = _Candidates(np.vstack(xyz), np.vstack(normal), np.concatenate(label),
                             np.concatenate(instance))
    return candidates, classes


@dataclass(frozen=True, eq=False)
class _StationTable:
    """The nearest stations of every cell of a 3D grid over the scene (local frame).

    low : (3,) float64 grid corner; cell : edge, metres; shape : (3,) cells per axis
    near : (C, K) int32 station indices, nearest first; len(stations) = none in range
    """

    low: np.ndarray
    cell: float
    shape: np.ndarray
    near: np.ndarray

    def cells(self, points: np.ndarray) -> np.ndarray:
        """(N,) int64 flat cell index of points (N, 3)."""
        index = np.floor((points - self.low) / self.cell).astype(np.int64)
        index = np.clip(index, 0, self.shape - 1)
        return (index[:, 0] * self.shape[1] + index[:, 1]) * self.shape[2] + index[:, 2]


def _station_table(points: np.ndarray, stations: np.ndarray, config: ScanConfig) -> _StationTable:
    low, high = points.min(axis=0), points.max(axis=0)
    cell = 4.0
    while np.prod(np.ceil((high - low) / cell) + 1) > 1_000_000:
        cell *= 2
    shape = (np.ceil((high - low) / cell) + 1).astype(np.int64)
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    centres = low + (grid + 0.5) * cell
    count = min(config.station_candidates, len(stations))
    _, near = cKDTree(stations).query(
        centres, k=count, distance_upper_bound=config.max_range + cell, workers=config.workers
    )
    return _StationTable(low, cell, shape, np.asarray(near, dtype=np.int32).reshape(len(centres), count))


def _seen_by(points, normals, stations, table: _StationTable, scene: RayScene, config: ScanConfig):
    """(N,) int64 index of the nearest facing station that sees each point, -1 if none.

    Stations come from the point's grid cell, nearest first; each is checked for range and
    incidence, and rays go to at most ``stations_per_point`` of them, stopping at the first
    that sees the point. Works in float32 (Embree's precision) in the local frame.
    """
    points = points.astype(np.float32)
    normals = normals.astype(np.float32)
    stations32 = stations.astype(np.float32)
    cell = table.cells(points)
    cos_max = np.float32(math.cos(math.radians(config.max_incidence_deg)))
    seen = np.full(len(points), -1, dtype=np.int64)
    tries = np.zeros(len(points), dtype=np.int64)
    active = np.arange(len(points))
    for k in range(table.near.shape[1]):
        station = table.near[cell[active], k]
        valid = station < len(stations)
        active, station = active[valid], station[valid]
        ray = stations32[station] - points[active]  # towards the station
        distance = np.sqrt(np.einsum("nj,nj->n", ray, ray))
        facing = np.einsum("nj,nj->n", ray, normals[active]) > cos_max * distance
        usable = facing & (distance <= config.max_range) & (distance > 0)
        todo, station = active[usable], station[usable]
        distance, ray = distance[usable], ray[usable]
        blocked = scene.blocked(stations32[station], -ray / distance[:, None],
                                distance - np.float32(config.occlusion_tolerance), threads=1)
        seen[todo[~blocked]] = station[~blocked]
        tries[todo] += 1
        active = active[(seen[active] < 0) & (tries[active] < config.stations_per_point)]
        if len(active) == 0:
            break
    return seen


def _visible(candidates: _Candidates, stations: np.ndarray, scene: RayScene, config: ScanConfig):
    """(N,) int64 seeing station per candidate (-1 = unseen), batched over threads."""
    n = len(candidates.xyz)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    table = _station_table(candidates.xyz, stations, config)

    def work(start):
        stop = min(start + config.chunk, n)
        return _seen_by(candidates.xyz[start:stop], candidates.normal[start:stop], stations, table,
                        scene, config)

    return np.concatenate(map_threads(work, config.workers, range(0, n, config.chunk)))


# --- measurement ------------------------------------------------------------------------


def add_range_noise(
    points: np.ndarray, stations: np.ndarray, config: ScanConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Move each point along its ray by Gaussian range noise, sigma = a + b * range.

    points : (N, 3) float64, metres, exact surface points; stations : (N, 3) float64, the
    station that measures each point, same frame
    Returns noisy points (N, 3), the exact ranges (N,) metres and the unit ray directions
    from station to point (N, 3).
    """
    ray = points - stations
    distance = np.sqrt(np.einsum("nj,nj->n", ray, ray))
    direction = ray / np.maximum(distance, 1e-12)[:, None]
    error = config.sigma(distance) * rng.standard_normal(len(points))
    return points + direction * error[:, None], distance, direction


def _intensity(label, classes, cosine, distance, config: ScanConfig, rng) -> np.ndarray:
    """(N,) uint16 intensity: reflectance x (0.25 + 0.75 cos incidence) x range falloff."""
    table = dict(config.reflectance)
    reflect = np.full(256, 0.5)
    for key, name in classes.items():
        reflect[key] = table.get(name, 0.5)
    value = reflect[label] * (0.25 + 0.75 * cosine) * np.exp(-distance / config.intensity_range_scale)
    value *= 1.0 + 0.03 * rng.standard_normal(len(value))
    return np.clip(np.round(value * 65535), 0, 65535).astype(np.uint16)


def simulate_scan(
    bridge: SynthBridge, config: ScanConfig | None = None, rng: np.random.Generator | None = None
) -> PointCloud:
    """A labelled terrestrial laser scan of ``bridge``, with occlusion and noise.

    bridge : elements (closed meshes) and terrain, project CRS
    config : the scan settings; ``ScanConfig()`` by default
    rng : random generator; ``np.random.default_rng(config.seed)`` when None. The same seed
        gives the same cloud.
    Returns a PointCloud: xyz (N, 3) float64, metres, project CRS; intensity (N,) uint16;
    label (N,) uint8 class id of ``DEFAULT_CLASSES`` (ground and vegetation included;
    unknown classes get new ids, see ``classes``); instance (N,) int32, the element's
    instance (plants 1..P, terrain 1); origin = the local frame used for ray casting.
    """
    config = config or ScanConfig()
    rng = rng if rng is not None else np.random.default_rng(config.seed)
    site = _site(bridge, config)
    stations = _stations(site, config)
    plants = _vegetation(site, stations, config, rng)
    meshes = [*bridge.elements, *plants, bridge.terrain]
    scene = _scene_of(meshes, site.origin, config.workers)
    candidates, classes = _candidates(meshes, site, config, dict(DEFAULT_CLASSES), rng)
    seen = _visible(candidates, stations, scene, config)
    keep = np.flatnonzero(seen >= 0)
    exact = candidates.xyz[keep]
    points, distance, direction = add_range_noise(exact, stations[seen[keep]], config, rng)
    cosine = -np.einsum("nj,nj->n", direction, candidates.normal[keep])
    label = candidates.label[keep]
    instance = candidates.instance[keep]
    intensity = _intensity(label, classes, cosine, distance, config, rng)
    if config.incomplete > 0:
        chosen_ids = [key for key, name in classes.items() if name in config.incomplete_classes]
        group = (label.astype(np.int64) << 32) | instance.astype(np.int64)
        kept = remove_parts(points, group, np.isin(label, chosen_ids), config.incomplete, rng,
                            config.incomplete_parts, config.incomplete_mode)
        points, label, instance, intensity = points[kept], label[kept], instance[kept], intensity[kept]
    crs = getattr(bridge.params, "crs", None) or config.crs
    return PointCloud(
        xyz=points + site.origin,
        intensity=intensity,
        label=label,
        instance=instance,
        classes=classes,
        origin=site.origin,
        crs=crs,
        source="simulated scan",
    )
