"""The build stage's inputs on disk: the mesh stage's folder (read through its
:class:`~bridgetwin.mesh.folder.MeshOutput`) and the CRS of the labeled point cloud."""

from __future__ import annotations

from pathlib import Path

from bridgetwin.core.errors import EmptyCloudError, InputFileError
from bridgetwin.core.types import ElementMesh
from bridgetwin.model.objects import MeshRecord

_DEVIATION_KEYS = ("mean_deviation", "deviation_mean", "mean_distance", "deviation")


def read_mesh_folder(folder: str | Path) -> tuple[list[ElementMesh], dict[tuple[str, int], MeshRecord]]:
    """Exactly the meshes that ``folder``/meshes.json lists as made, sorted by (class,
    instance), and their records keyed by (class, instance). Other ``*.ply`` files in the
    folder (a stale mesh of an instance that failed, a copy) are not part of the model.

    Raises :class:`InputFileError` naming the folder when it is missing, has no index or
    lists no mesh.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.mesh.folder import write_results
    >>> from bridgetwin.mesh.objects import MeshResult
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = MeshResult("pier", 1, "partition", ElementMesh(box.vertices, box.faces, "pier", 1), points=800, seconds=0.1)
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = write_results([pier], folder)
    >>> meshes, records = read_mesh_folder(folder)
    >>> [(m.class_name, m.instance) for m in meshes], records[("pier", 1)].method
    ([('pier', 1)], 'partition')
    """
    from bridgetwin.mesh.folder import MeshOutput

    output = MeshOutput(folder)
    if not output.folder.is_dir():
        raise InputFileError(f"{folder}: mesh folder not found; give the mesh stage's output folder")
    made = [item for item in output.read_index() if item["status"] == "ok"]
    if not made:
        raise InputFileError(f"{output.index}: lists no mesh that was made; run `bridgetwin mesh` first")
    records = {}
    for item in made:
        record = _record(item)
        records[(record.class_name, record.instance)] = record
    meshes = sorted((mesh for _, mesh in output.read_meshes(made)), key=lambda m: (m.class_name, m.instance))
    return meshes, records


def _record(item: dict) -> MeshRecord:
    deviation = None
    for key in _DEVIATION_KEYS:
        value = item.get(key)
        if isinstance(value, dict):
            value = value.get("mean")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            deviation = float(value)
            break
    method = item.get("method")
    params = item.get("params") if isinstance(item.get("params"), dict) else {}
    completion = params.get("completion") if isinstance(params.get("completion"), dict) else {}
    surface = params.get("surface") if isinstance(params.get("surface"), dict) else {}

    def share(key: str) -> float | None:
        value = surface.get(key)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value <= 1
        return float(value) if ok else None

    label = None
    if isinstance(completion.get("status"), str):
        template = completion.get("template")
        label = completion["status"] + (f" (template {template})" if isinstance(template, str) else "")
    return MeshRecord(
        class_name=item["class"],
        instance=item["instance"],
        method=str(method) if method is not None else None,
        watertight=item.get("watertight"),
        mean_deviation=deviation,
        file=item["file"],
        completion=label,
        surface_points=share("points"),
        surface_design=share("design"),
        ground_cut=_ground_cut(params.get("ground")),
    )


def _ground_cut(record: object) -> str | None:
    """The mesh stage's record of a cut at the ground surface as one label, or None."""
    if not isinstance(record, dict) or not isinstance(record.get("status"), str):
        return None
    status, removed = record["status"], record.get("removed")
    if status == "cut" and isinstance(removed, (int, float)) and not isinstance(removed, bool):
        return f"cut at the ground surface ({max(float(removed), 0.0):.0%} of the filled solid below it)"
    if status == "refused" and isinstance(record.get("reason"), str):
        return f"not cut at the ground surface: {record['reason'][:200]}"
    return status[:200]


def cloud_crs(path: str | Path) -> str | None:
    """The CRS identifier stored in a labeled point cloud (LAS/LAZ header), or None for
    formats that do not carry one. Raises :class:`InputFileError` when the file is missing.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> from bridgetwin.io import write_cloud
    >>> path = write_cloud(PointCloud(np.zeros((3, 3))), Path(tempfile.mkdtemp()) / "labeled.xyz")
    >>> cloud_crs(path) is None
    True
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: point cloud not found; give the labeled cloud of `bridgetwin segment`")
    if path.suffix.lower() in (".las", ".laz"):
        from bridgetwin.io import las_info

        info = las_info(path)
        if info.count == 0:
            raise EmptyCloudError(f"{path}: the labeled cloud has no points; give the cloud `bridgetwin segment` wrote")
        return info.crs
    return None
