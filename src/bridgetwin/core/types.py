"""Frozen dataclasses passed between stages.

Conventions (see DESIGN.md): metres everywhere; points are float64 in the file's CRS;
``origin`` is a local origin a stage may subtract for precision and add back on output.
Section images index rows by height ``h`` (row 0 = highest) and columns by offset ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from bridgetwin.core.classes import DEFAULT_CLASSES
from bridgetwin.core.errors import EmptyCloudError, InvalidCloudError, ParameterError


#: metres from the CRS's origin; a coordinate beyond it is no place on Earth but a corrupt
#: scale, offset or export, and grids over such a cloud would take terabytes
MAX_COORDINATE = 1e9

#: metres; an axis longer in plan is a stray or mistyped row, not a bridge
MAX_AXIS_LENGTH = 1e6


def _optional(array, dtype, shape_tail: tuple[int, ...], n: int, name: str):
    if array is None:
        return None
    array = np.ascontiguousarray(array, dtype=dtype)
    if array.shape != (n, *shape_tail):
        raise InvalidCloudError(
            f"point cloud: '{name}' has shape {array.shape}, expected {(n, *shape_tail)}"
        )
    return array


@dataclass(frozen=True, eq=False)
class PointCloud:
    """A point cloud with optional per-point attributes.

    xyz : (N, 3) float64, metres, project CRS
    intensity : (N,) uint16 or None
    rgb : (N, 3) uint16 or None (LAS convention, 0-65535)
    normals : (N, 3) float32 or None, unit vectors
    label : (N,) uint8 or None, class id; 0 = unlabeled; names in ``classes``
    instance : (N,) int32 or None, instance number within its class; 0 = none
    classes : class id -> class name
    origin : (3,) float64, local origin in the CRS
    crs : CRS identifier such as "EPSG:2056", or None when unknown
    source : the file the points came from, for messages
    """

    xyz: np.ndarray
    intensity: np.ndarray | None = None
    rgb: np.ndarray | None = None
    normals: np.ndarray | None = None
    label: np.ndarray | None = None
    instance: np.ndarray | None = None
    classes: dict[int, str] = field(default_factory=lambda: dict(DEFAULT_CLASSES))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    crs: str | None = None
    source: str = "<memory>"

    def __post_init__(self) -> None:
        xyz = np.ascontiguousarray(self.xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise InvalidCloudError(f"{self.source}: xyz has shape {xyz.shape}, expected (N, 3)")
        if not np.isfinite(xyz).all():
            bad = int((~np.isfinite(xyz).all(axis=1)).sum())
            raise InvalidCloudError(
                f"{self.source}: {bad} point(s) have NaN or infinite coordinates; "
                "remove them before loading (e.g. filter the export)"
            )
        if len(xyz) and np.abs(xyz).max() > MAX_COORDINATE:
            bad = int((np.abs(xyz) > MAX_COORDINATE).any(axis=1).sum())
            raise InvalidCloudError(
                f"{self.source}: {bad} point(s) lie more than {MAX_COORDINATE:g} m from the CRS's "
                "origin (a corrupt scale or offset); remove them or export the cloud again"
            )
        n = len(xyz)
        object.__setattr__(self, "xyz", xyz)
        object.__setattr__(self, "intensity", _optional(self.intensity, np.uint16, (), n, "intensity"))
        object.__setattr__(self, "rgb", _optional(self.rgb, np.uint16, (3,), n, "rgb"))
        object.__setattr__(self, "normals", _optional(self.normals, np.float32, (3,), n, "normals"))
        object.__setattr__(self, "label", _optional(self.label, np.uint8, (), n, "label"))
        object.__setattr__(self, "instance", _optional(self.instance, np.int32, (), n, "instance"))
        object.__setattr__(self, "origin", np.asarray(self.origin, dtype=np.float64).reshape(3))
        object.__setattr__(self, "classes", {int(k): str(v) for k, v in self.classes.items()})

    def __len__(self) -> int:
        return len(self.xyz)

    def subset(self, selection: np.ndarray) -> PointCloud:
        """The points selected by a boolean mask or an index array, with all attributes."""

        def pick(array):
            return None if array is None else array[selection]

        return replace(
            self,
            xyz=self.xyz[selection],
            intensity=pick(self.intensity),
            rgb=pick(self.rgb),
            normals=pick(self.normals),
            label=pick(self.label),
            instance=pick(self.instance),
        )

    def with_labels(
        self, label: np.ndarray, instance: np.ndarray | None, classes: dict[int, str]
    ) -> PointCloud:
        """The same points with a new class label, instance id and class table."""
        return replace(self, label=label, instance=instance, classes=classes)

    def require_points(self, what: str) -> PointCloud:
        """Raise :class:`EmptyCloudError` naming ``what`` when the cloud is empty."""
        if len(self) == 0:
            raise EmptyCloudError(f"{self.source}: the point cloud is empty; {what} needs points")
        return self

    def attributes(self) -> list[str]:
        """Names of the optional attributes present."""
        names = ["intensity", "rgb", "normals", "label", "instance"]
        return [name for name in names if getattr(self, name) is not None]

    @staticmethod
    def concatenate(clouds: list[PointCloud]) -> PointCloud:
        """One cloud from several; an attribute survives only if every part has it."""
        if not clouds:
            raise EmptyCloudError("concatenate: no point clouds given")

        def join(name):
            parts = [getattr(c, name) for c in clouds]
            return None if any(p is None for p in parts) else np.concatenate(parts)

        first = clouds[0]
        return replace(
            first,
            xyz=np.concatenate([c.xyz for c in clouds]),
            intensity=join("intensity"),
            rgb=join("rgb"),
            normals=join("normals"),
            label=join("label"),
            instance=join("instance"),
        )


@dataclass(frozen=True, eq=False)
class ElementMesh:
    """A triangle mesh of one element instance.

    vertices : (V, 3) float64, metres, project CRS
    faces : (F, 3) int64, counter-clockwise seen from outside
    class_name : element class (ontology key), e.g. "pier"
    instance : instance number within the class, from 1
    """

    vertices: np.ndarray
    faces: np.ndarray
    class_name: str
    instance: int = 1

    def __post_init__(self) -> None:
        vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise ParameterError(f"mesh {self.name}: vertices have shape {vertices.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise ParameterError(f"mesh {self.name}: faces have shape {faces.shape}")
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces)

    @property
    def name(self) -> str:
        """``<class>_<instance>``, e.g. ``pier_3``; used for file names."""
        return f"{self.class_name}_{self.instance}"

    def to_trimesh(self):
        """A :class:`trimesh.Trimesh` view of this mesh (no processing)."""
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)


def axis_problem(points: np.ndarray) -> str | None:
    """What makes the (M, 3) axis polyline ``points`` unusable, or None: NaN or infinite
    coordinates, coordinates beyond :data:`MAX_COORDINATE`, a plan length beyond
    :data:`MAX_AXIS_LENGTH` (its frame would take that length over half a metre nodes)."""
    if not np.isfinite(points).all():
        return "the axis has NaN or infinite coordinates"
    if np.abs(points).max() > MAX_COORDINATE:
        return f"the axis has coordinates more than {MAX_COORDINATE:g} m from the CRS's origin"
    length = float(np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1).sum())
    if length > MAX_AXIS_LENGTH:
        return f"the axis is {length / 1000:,.0f} km long in plan, more than {MAX_AXIS_LENGTH / 1000:g} km"
    return None


@dataclass(frozen=True, eq=False)
class Alignment:
    """The bridge axis: a 3D polyline in the project CRS, stations increasing along it.

    points : (M, 3) float64, metres; x, y in plan, z the height of the axis (deck top)
    The station/offset/height frame lives in :mod:`bridgetwin.axis.frame`.
    """

    points: np.ndarray

    def __post_init__(self) -> None:
        points = np.ascontiguousarray(self.points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
            raise ParameterError(
                f"alignment: needs at least 2 points of (x, y, z), got shape {points.shape}"
            )
        problem = axis_problem(points)
        if problem is not None:
            raise ParameterError(f"alignment: {problem}")
        object.__setattr__(self, "points", points)

    @property
    def length(self) -> float:
        """Length in plan, metres."""
        return float(np.linalg.norm(np.diff(self.points[:, :2], axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class SectionImage:
    """A slice of the cloud flattened to an 8-bit image.

    image : (H, W) uint8; rows are height h (row 0 = highest), columns are offset t
    pixel_size : edge of one pixel (= one voxel), metres
    t0 : offset of the left edge of column 0, metres
    h0 : height of the top edge of row 0, metres
    station : station of the slice centre, metres; thickness : slice thickness, metres
    view : "cross" (a cross-section) or "longitudinal" (columns are stations instead of t)

    Pixel (row, col) covers t in [t0 + col*px, t0 + (col+1)*px) and
    h in (h0 - (row+1)*px, h0 - row*px].
    """

    image: np.ndarray
    pixel_size: float
    t0: float
    h0: float
    station: float
    thickness: float
    view: Literal["cross", "longitudinal"] = "cross"

    def pixel_of(self, t: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) int arrays of the pixels containing offsets ``t`` and heights ``h``."""
        col = np.floor((np.asarray(t) - self.t0) / self.pixel_size).astype(np.int64)
        row = np.floor((self.h0 - np.asarray(h)) / self.pixel_size).astype(np.int64)
        return row, col

    def centre_of(self, row: np.ndarray, col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(t, h) of pixel centres."""
        t = self.t0 + (np.asarray(col) + 0.5) * self.pixel_size
        h = self.h0 - (np.asarray(row) + 0.5) * self.pixel_size
        return t, h


def _checked_section(section, name: str) -> tuple[tuple[np.ndarray, ...], ...]:
    """``section`` as a tuple of polygons of (K, 2) float64 rings; TemplateError when a
    ring is not K >= 3 finite points or a polygon has no ring."""
    from bridgetwin.core.errors import TemplateError

    polygons = []
    for polygon in section:
        rings = tuple(np.asarray(ring, dtype=np.float64) for ring in polygon)
        if not rings or any(r.ndim != 2 or r.shape[0] < 3 or r.shape[1] != 2 or not np.isfinite(r).all()
                            for r in rings):
            raise TemplateError(
                f"template {name}: every polygon of its design section must be rings of at least 3 finite "
                "(right, up) points; draw the section again"
            )
        polygons.append(rings)
    if not polygons:
        raise TemplateError(f"template {name}: its design section has no polygon; leave it out instead")
    return tuple(polygons)


#: most times a template's element may appear in one section
MAX_EXPECTED_COUNT = 10_000


@dataclass(frozen=True, eq=False)
class Template:
    """An element template: its expected look in a section image.

    image : (H, W) uint8, same conventions as :class:`SectionImage`
    mask : (H, W) bool, True where the element is; the rest is context
    class_name : element class, an ontology key (any name is accepted)
    pixel_size : metres per pixel
    view : "cross" or "longitudinal"
    name : template name (file stem)
    expected_count : how many times it appears per section, or None if unknown
    rotation_range : allowed rotation, degrees (min, max); (0, 0) = none
    scale_range : allowed scale (min, max); (1, 1) = none
    anchor : (t, h) of the template's top-left corner in the design section, when known
        (a longitudinal template: (station, h))
    offset : a longitudinal template's slab offset t, metres (the elevation it was drawn
        in); the segmentation cuts a longitudinal section there and at its mirror. None =
        the configured offsets
    anchor_xyz : (x, y, z) of the anchor in the project CRS, when the template was derived
        from a scan: the segmentation re-expresses the anchor in the frame of the axis it
        uses, so a template derived with one axis is looked for in the right place with
        another (an estimated axis, then a design axis at another height)
    section : the element's exact design section, when the template was drawn from the
        design (``bridgetwin synth`` writes it; a derived template has none): polygons,
        each (outer ring, hole rings ...), every ring (K >= 3, 2) float64 metres from the
        template's top-left corner, right and up (h <= 0 below the corner); a cross view
        in (t, h), a longitudinal one in (station, h). The mesh stage builds hidden faces
        from it instead of from the mask, whose pixels are coarser than a pavement is
        thick. None = only the mask knows the section
    depth, top_depth : how far an element across the axis reaches along it, metres, and
        how far its top does where it is level with the road (a back wall's), when its
        labeled points show it (``template derive`` measures both): the segmentation keeps
        a wall's points that far behind its face its own, and gives it the road over it
        that far. None = unknown, or no top at the road's level
    """

    image: np.ndarray
    mask: np.ndarray
    class_name: str
    pixel_size: float
    view: Literal["cross", "longitudinal"] = "cross"
    name: str = "template"
    expected_count: int | None = None
    rotation_range: tuple[float, float] = (0.0, 0.0)
    scale_range: tuple[float, float] = (1.0, 1.0)
    anchor: tuple[float, float] | None = None
    offset: float | None = None
    anchor_xyz: tuple[float, float, float] | None = None
    section: tuple[tuple[np.ndarray, ...], ...] | None = None
    depth: float | None = None
    top_depth: float | None = None

    def __post_init__(self) -> None:
        from bridgetwin.core.errors import TemplateError

        image = np.ascontiguousarray(self.image, dtype=np.uint8)
        mask = np.ascontiguousarray(self.mask, dtype=bool)
        if image.ndim != 2 or image.shape != mask.shape:
            raise TemplateError(
                f"template {self.name}: image {image.shape} and mask {mask.shape} "
                "must be 2D and of the same size"
            )
        if not mask.any():
            raise TemplateError(
                f"template {self.name}: the element mask is empty; mark the element's pixels"
            )
        if not (np.isfinite(self.pixel_size) and self.pixel_size > 0):
            raise TemplateError(
                f"template {self.name}: pixel_size must be a finite number > 0 metres, got {self.pixel_size}"
            )
        if self.expected_count is not None and not 1 <= self.expected_count <= MAX_EXPECTED_COUNT:
            raise TemplateError(
                f"template {self.name}: expected_count must be a whole number from 1 to "
                f"{MAX_EXPECTED_COUNT:,} (times the element appears per section), got {self.expected_count}"
            )
        if self.view not in ("cross", "longitudinal"):
            raise TemplateError(
                f"template {self.name}: view must be 'cross' or 'longitudinal', got {self.view!r}"
            )
        object.__setattr__(self, "image", image)
        object.__setattr__(self, "mask", mask)
        if self.section is not None:
            object.__setattr__(self, "section", _checked_section(self.section, self.name))
