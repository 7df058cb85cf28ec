"""The mesh stage: one closed mesh per labeled element instance.

Each instance is meshed on its own; an instance that cannot be meshed (fewer than 4
points, all on a plane, NaN coordinates, parameters that leave no cell) gets a
:class:`MeshResult` with its reason and the other instances go on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import BridgetwinError, InputFileError, MeshError, ParameterError
from bridgetwin.core.classes import DEFAULT_CLASSES, UNLABELED
from bridgetwin.core.names import check_name
from bridgetwin.core.types import ElementMesh, PointCloud, Template
from bridgetwin.mesh.across import across_sweep
from bridgetwin.mesh.baselines import alpha_shape_mesh, ball_pivoting_mesh, poisson_mesh
from bridgetwin.mesh.circle import (
    circle_profile,
    fit_circle,
    mask_is_disk,
    template_disk,
)
from bridgetwin.mesh.config import (
    ACROSS_CLASSES,
    AXIS_CLASSES,
    METHODS,
    POINT_PROFILE_CLASSES,
    SWEEP_CLASSES,
    MeshConfig,
)
from bridgetwin.mesh.fit import fit_profiles_to_points
from bridgetwin.mesh.frames import element_frame
from bridgetwin.mesh.geometry import convex_hull_mesh, is_watertight
from bridgetwin.mesh.partition import check_instance_points, partition_mesh
from bridgetwin.mesh.profile import (
    fit_template_profiles,
    profiles_from_points,
    sweep_mesh,
    sweep_stations,
)
from bridgetwin.mesh.simplify import simplify_mesh
from bridgetwin.model.ontology import class_kinds

#: Labeled classes that are not bridge elements and are never meshed.
NOT_ELEMENTS: frozenset[str] = frozenset({DEFAULT_CLASSES[UNLABELED]}) | class_kinds().not_structural


@dataclass(frozen=True, eq=False)
class SweepHint:
    """What segmentation found for a prismatic element.

    template : the matched cross-section template (its mask is the profile), or None
    stations : (S,) float64, metres, the stations where it matched, or None
    anchor : (t, h) of the template's top-left corner where it matched; None = design anchor
    """

    template: Template | None = None
    stations: np.ndarray | None = None
    anchor: tuple[float, float] | None = None


@dataclass(frozen=True, eq=False)
class MeshResult:
    """The outcome for one instance.

    mesh : the closed mesh, or None when the instance failed (``error`` says why)
    method : the method used ("partition", "sweep", "alpha", "bpa", "poisson")
    points : points of the instance; seconds : wall time of its meshing
    params : the parameters used (partition cells and overlap, sweep profile, ...)
    """

    class_name: str
    instance: int
    method: str
    mesh: ElementMesh | None
    points: int
    seconds: float
    params: dict = field(default_factory=dict)
    error: str | None = None

    @property
    def name(self) -> str:
        return f"{self.class_name}_{self.instance}"

    @property
    def ok(self) -> bool:
        return self.mesh is not None


def resolve_method(method: str, class_name: str, axis: AxisFrame | None) -> str:
    """The concrete method: with a known axis, ``auto`` sweeps prismatic classes along it
    (SWEEP_CLASSES) and prisms across the bridge across it (ACROSS_CLASSES); it
    partitions the other classes, and every class when the axis is unknown."""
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
    return [circle_profile(circle.centre, circle.radius, config.circle_vertices)], circle.inliers, source


def _template_profiles(sth: np.ndarray, template: Template, anchor, config: MeshConfig):
    """The template's outline moved onto the points, then (``fit_profile``) its edges fitted
    to them. Returns (profiles or None, description of the profile's source)."""
    fitted, shrink, misfit = fit_template_profiles(
        template, sth, config.profile_epsilon, config.template_shrinks, anchor
    )
    if misfit > config.template_misfit:  # the points are not where the template is (a stray fragment)
        return None, f"points (template {template.name} lies {misfit:.2f} m from them on average)"
    source = f"template {template.name} (outline moved {shrink} px inward to fit the points)"
    if config.fit_profile:
        fitted, report = fit_profiles_to_points(fitted, sth[:, 1:], template.pixel_size, config)
        source += f"; {report.describe()}"
    return fitted, source


def _sweep(xyz, class_name, instance, axis, hint: SweepHint | None, config: MeshConfig):
    if axis is None:
        raise MeshError(f"{class_name}_{instance}: the sweep needs the bridge axis; pass it (--axis)")
    check_instance_points(xyz, f"{class_name}_{instance}")
    if len(xyz) > config.sweep_sample:
        xyz = xyz[np.random.default_rng(0).choice(len(xyz), config.sweep_sample, replace=False)]
    sth = axis.to_sth(xyz)
    lo, hi = np.quantile(sth[:, 0], [0.0, 1.0])
    profiles, source = None, "points"
    template = None if hint is None else hint.template
    if template is not None and mask_is_disk(template.mask, config):
        profiles, inliers, source = _circle_profiles(sth, template, hint.anchor, config)
        if inliers is not None:
            lo, hi = np.quantile(sth[inliers, 0], [0.0, 1.0])
    elif template is not None and class_name not in POINT_PROFILE_CLASSES:
        profiles, source = _template_profiles(sth, template, hint.anchor, config)
    if profiles is None:
        profiles = profiles_from_points(sth, config)
    stations = sweep_stations((lo, hi), config.sweep_station_step, None if hint is None else hint.stations)
    mesh = sweep_mesh(profiles, axis, stations, class_name, instance)
    params = {
        "profile": source,
        "profile_area": float(sum(p.area for p in profiles)),
        "voids": int(sum(len(p.holes) for p in profiles)),
        "stations": [float(stations[0]), float(stations[-1])],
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
    cells: tuple[int, int, int] | None = None,
    overlap: float | None = None,
    simplify: bool = True,
) -> MeshResult:
    """Mesh one instance's points ``xyz`` (N, 3), metres, project CRS.

    A :class:`MeshError` or :class:`ParameterError` for this instance is caught and
    returned in the result's ``error``; an unknown ``method`` raises.
    """
    chosen = resolve_method(method, class_name, axis)
    start = time.perf_counter()
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    try:
        params = {}
        if chosen == "sweep" and class_name in ACROSS_CLASSES:
            mesh, params = _across(xyz, class_name, instance, axis, config)
            if mesh is None:  # the section cannot be told from the points
                chosen, params = "partition", {"across": params}
        elif chosen == "sweep":
            mesh, params = _sweep(xyz, class_name, instance, axis, hint, config)
        if chosen == "partition":
            frame = element_frame(xyz, class_name, axis, AXIS_CLASSES) if len(xyz) else None
            mesh, p = partition_mesh(xyz, frame, class_name, instance, config, cells, overlap)
            params = {**params, "frame": frame.kind, **p.to_dict()}
        elif chosen != "sweep":
            check_instance_points(xyz, f"{class_name}_{instance}")
            build = {"alpha": alpha_shape_mesh, "bpa": ball_pivoting_mesh, "poisson": poisson_mesh}[chosen]
            mesh, params = build(xyz, class_name, instance, config), {}
        # a round profile is already as coarse as its circle allows: decimating it would
        # cut the section's area
        round_profile = str(params.get("profile", "")).startswith("circle")
        if simplify and config.simplify_tolerance > 0 and chosen in ("partition", "sweep") and not round_profile:
            before = len(mesh.faces)
            mesh = simplify_mesh(mesh, config.simplify_tolerance, "manifold", config.simplify_max_area_change)
            params["triangles_before_simplify"] = before
        if chosen in ("partition", "sweep") and not is_watertight(mesh):
            mesh = convex_hull_mesh(mesh)
            params["fallback"] = "convex hull: the union touched itself at a vertex or an edge"
    except (MeshError, ParameterError) as error:
        return MeshResult(class_name, instance, chosen, None, len(xyz), time.perf_counter() - start, {}, str(error))
    return MeshResult(class_name, instance, chosen, mesh, len(xyz), time.perf_counter() - start, params)


def instances(cloud: PointCloud) -> list[tuple[str, int, np.ndarray]]:
    """(class name, instance, point indices) of every element instance in ``cloud``.

    Classes in :data:`NOT_ELEMENTS` are skipped. Points with instance 0 count as one
    instance 1 when their class has no numbered instances, and are left out otherwise.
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


def hints_from_templates(cloud: PointCloud, templates: list[Template], axis: AxisFrame) -> dict[str, SweepHint]:
    """A :class:`SweepHint` per instance of a sweep class, from design templates.

    Of the cross-section templates of an instance's class, the one whose mask lies nearest
    to the instance's median offset is used (left and right guardrails differ); the
    stations come from the instance's points. For classes in :data:`POINT_PROFILE_CLASSES`
    the template is used only when its mask is a disk (a circle is then fitted to the
    points); otherwise their profile comes from their points.
    """
    hints: dict[str, SweepHint] = {}
    for name, number, members in instances(cloud):
        own = [t for t in templates if t.class_name == name and t.view == "cross" and t.anchor is not None]
        if name not in SWEEP_CLASSES or not own:
            continue
        t_points = float(np.median(axis.to_sth(cloud.xyz[members[:: max(len(members) // 2000, 1)]])[:, 1]))

        def mask_offset(template: Template) -> float:
            cols = np.flatnonzero(template.mask.any(axis=0))
            return template.anchor[0] + (cols.mean() + 0.5) * template.pixel_size

        best = min(own, key=lambda t: abs(mask_offset(t) - t_points))
        hints[f"{name}_{number}"] = SweepHint(template=best)
    return hints


def mesh_cloud(
    cloud: PointCloud,
    method: str = "auto",
    axis: AxisFrame | None = None,
    hints: dict[str, SweepHint] | None = None,
    config: MeshConfig = MeshConfig(),
    cells: tuple[int, int, int] | None = None,
    overlap: float | None = None,
    simplify: bool = True,
    progress=None,
) -> list[MeshResult]:
    """One :class:`MeshResult` per element instance of the labeled ``cloud``.

    hints : per class name (or ``<class>_<instance>``) what template matching found,
        used by the sweep; without one the profile comes from the points
    progress : optional callable(name) told before each instance
    """
    resolve_method(method, "", axis)
    found = instances(cloud)
    if not found:
        raise MeshError(f"{cloud.source}: no labeled element instances to mesh")
    for name in sorted({name for name, _, _ in found}):
        check_name(name, f"{cloud.source}: class", InputFileError)  # it names the mesh files
    hints = hints or {}
    results = []
    for name, number, members in found:
        if progress is not None:
            progress(f"{name}_{number}")
        hint = hints.get(f"{name}_{number}", hints.get(name))
        try:
            result = mesh_instance(
                cloud.xyz[members], name, number, method, axis, hint, config, cells, overlap, simplify
            )
        except BridgetwinError as error:  # an instance-level failure of another kind
            result = MeshResult(name, number, method, None, len(members), 0.0, {}, str(error))
        except Exception as error:  # noqa: BLE001 - a library failing on one instance's points
            # (shapely, scipy's qhull, manifold) must not abort the others; it is recorded
            # in meshes.json and makes the stage exit non-zero
            result = MeshResult(name, number, method, None, len(members), 0.0, {},
                                f"{type(error).__name__}: {error}")
        results.append(result)
    return results
