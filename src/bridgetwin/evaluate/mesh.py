"""Mesh metrics: deviation from points to a mesh (the figure the paper took from Cyclone
3DR), from a mesh to the true surface, closure, volume and triangle counts.

Distances are exact point-to-triangle distances: the mesh is subdivided until no edge is
longer than ``max_edge`` (the surface is unchanged), the ``candidates`` triangles whose
centroids are nearest to a point are found with a KD-tree, and the closest point on each
is computed (trimesh.triangles.closest_point). Per instance at most ``sample`` points are
used (a seeded random subset), which keeps the mean within a fraction of a millimetre.

Volumes are compared with the whole true element and with its part above the ground
surface (:func:`volume_above_ground`): a pier's buried foot is never scanned, so the
second figure is what a mesh from the points can reach.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.distance import point_mesh_distance
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.terrain import ground_solid


def volume_above_ground(truth: ElementMesh, terrain: ElementMesh) -> float:
    """Volume, cubic metres, of the closed mesh ``truth`` above the ground surface
    ``terrain`` (an open height field, :func:`bridgetwin.mesh.terrain.ground_solid`): the truth less the ground
    under the surface. Parts outside the terrain's extent in plan count as above it."""
    from bridgetwin.mesh.geometry import to_manifold

    centre = truth.vertices.mean(axis=0)
    bottom = float(min(truth.vertices[:, 2].min(), terrain.vertices[:, 2].min())) - 1.0
    below = ground_solid(terrain, bottom, centre)
    local = ElementMesh(truth.vertices - centre, truth.faces, truth.class_name, truth.instance)
    ground = ElementMesh(below.vertices - centre, below.faces, "ground")
    return float((to_manifold(local) - to_manifold(ground)).volume())


@dataclass(frozen=True)
class MeshMetrics:
    """The figures for one instance; lengths in metres, volumes in cubic metres.

    mean_deviation, p95_deviation : distance from the instance's points to its mesh
    truth_mean, truth_p95 : distance from points sampled on the mesh to the true surface
        (None without a truth mesh)
    watertight : closed, manifold, consistently wound
    volume : enclosed volume (None if not watertight); true_volume : of the truth mesh
    volume_error : (volume - true_volume) / true_volume, or None
    true_volume_above_ground : of the truth mesh above the ground surface (None without
        a terrain); volume_error_above_ground : (volume - that) / that, or None
    truth : the true element compared with (``<class>_<n>``: the one of its class whose
        centre lies nearest, as segmented instances are numbered in their own order)
    surface_from_points, surface_from_design : shares of the mesh surface on the points
        and completed from the template's design (``meshes.json``), or None
    """

    class_name: str
    instance: int
    method: str
    watertight: bool
    mean_deviation: float | None
    p95_deviation: float | None
    truth_mean: float | None
    truth_p95: float | None
    volume: float | None
    true_volume: float | None
    volume_error: float | None
    triangles: int
    points: int
    seconds: float | None
    error: str | None = None
    true_volume_above_ground: float | None = None
    volume_error_above_ground: float | None = None
    truth: str | None = None
    surface_from_points: float | None = None
    surface_from_design: float | None = None

    def to_dict(self) -> dict:
        record = asdict(self)
        record["class"] = record.pop("class_name")
        return record


def _sample(points: np.ndarray, count: int, seed: int) -> np.ndarray:
    if len(points) <= count:
        return points
    return points[np.random.default_rng(seed).choice(len(points), count, replace=False)]


def evaluate_mesh(
    mesh: ElementMesh,
    points: np.ndarray | None,
    truth: ElementMesh | None = None,
    method: str = "",
    seconds: float | None = None,
    sample: int = 20000,
    seed: int = 0,
    terrain: ElementMesh | None = None,
) -> MeshMetrics:
    """Metrics of one mesh against its points (N, 3) and, if given, its truth mesh and
    the ground surface ``terrain`` (for the volume above the ground)."""
    import trimesh

    mean = p95 = truth_mean = truth_p95 = None
    if points is not None and len(points):
        d = point_mesh_distance(_sample(points, sample, seed), mesh.vertices, mesh.faces)
        mean, p95 = float(d.mean()), float(np.quantile(d, 0.95))
    volume = mesh_volume(mesh)
    true_volume = None if truth is None else mesh_volume(truth)
    if truth is not None:
        surface, _ = trimesh.sample.sample_surface(mesh.to_trimesh(), min(sample, 20000), seed=seed)
        d = point_mesh_distance(surface, truth.vertices, truth.faces)
        truth_mean, truth_p95 = float(d.mean()), float(np.quantile(d, 0.95))
    error = None
    if volume is not None and true_volume:
        error = (volume - true_volume) / true_volume
    above = above_error = None
    if truth is not None and terrain is not None:
        above = volume_above_ground(truth, terrain)
        if volume is not None and above > 0:
            above_error = (volume - above) / above
    return MeshMetrics(
        mesh.class_name, mesh.instance, method, is_watertight(mesh), mean, p95, truth_mean, truth_p95,
        volume, true_volume, error, int(len(mesh.faces)), 0 if points is None else int(len(points)), seconds,
        None, above, above_error,
    )


def failed_metrics(class_name: str, instance: int, method: str, points: int, error: str, true_volume=None) -> MeshMetrics:
    """The row of an instance that has no mesh."""
    return MeshMetrics(class_name, instance, method, False, None, None, None, None, None, true_volume,
                       None, 0, points, None, error)


def evaluate_folder(folder, cloud=None, truth_folder=None, sample: int = 20000) -> list[MeshMetrics]:
    """One :class:`MeshMetrics` per instance listed in ``folder``/meshes.json.

    cloud : the labeled PointCloud the meshes were made from (deviation of its points)
    truth_folder : folder of true meshes ``<class>_<instance>.ply`` (optional); its
        ``ground_1.ply``, when there, is the ground surface for the volume above ground
    Failed instances give a row with their reason.
    """
    from pathlib import Path

    from bridgetwin.io.mesh import read_mesh
    from bridgetwin.mesh.folder import MeshOutput
    from bridgetwin.mesh.objects import instances

    output = MeshOutput(folder)
    points = {}
    if cloud is not None:
        points = {f"{n}_{i}": cloud.xyz[m] for n, i, m in instances(cloud)}
    terrain = None
    if truth_folder is not None and (Path(truth_folder) / "ground_1.ply").is_file():
        terrain = read_mesh(Path(truth_folder) / "ground_1.ply")
    truths = _truth_meshes(truth_folder)
    rows = []
    for record, mesh in output.read_meshes():
        name = f"{record['class']}_{record['instance']}"
        where = mesh.vertices.mean(axis=0) if mesh is not None else (
            points[name].mean(axis=0) if name in points and len(points[name]) else None)
        true_name = nearest_truth(truths, record["class"], where, name)
        truth = None if true_name is None else truths[true_name]
        shares = (record.get("params") or {}).get("surface") or {}
        extra = {"truth": true_name, "surface_from_points": shares.get("points"),
                 "surface_from_design": shares.get("design")}
        if mesh is None:
            true_volume = None if truth is None else mesh_volume(truth)
            row = failed_metrics(record["class"], record["instance"], record.get("method", ""),
                                 record.get("points", 0), record.get("error") or "no mesh", true_volume)
            if truth is not None and terrain is not None:
                row = replace(row, true_volume_above_ground=volume_above_ground(truth, terrain))
            rows.append(replace(row, **extra))
            continue
        row = evaluate_mesh(mesh, points.get(name), truth, record.get("method", ""),
                            record.get("seconds"), sample, terrain=terrain)
        rows.append(replace(row, **extra))
    return rows


def _truth_meshes(truth_folder) -> dict[str, ElementMesh]:
    """The true element meshes ``<class>_<n>.ply`` of a truth folder (not the ground)."""
    from pathlib import Path

    from bridgetwin.io.mesh import read_mesh

    if truth_folder is None:
        return {}
    return {path.stem: read_mesh(path) for path in sorted(Path(truth_folder).glob("*_*.ply"))
            if path.stem != "ground_1"}


def nearest_truth(truths: dict[str, ElementMesh], class_name: str, where: np.ndarray | None,
                  name: str) -> str | None:
    """The true element of ``class_name`` whose vertex centre lies nearest ``where`` (3,),
    metres; ``name`` itself when ``where`` is unknown and it is a true element's name.
    Segmented instances are numbered in the order segment found them, not as the truth."""
    own = {key: mesh for key, mesh in truths.items() if mesh.class_name == class_name or
           key.rsplit("_", 1)[0] == class_name}
    if where is None or not own:
        return name if name in truths else None
    return min(own, key=lambda key: float(np.linalg.norm(own[key].vertices.mean(axis=0) - where)))
