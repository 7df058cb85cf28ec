"""The build stage's inputs on disk: a folder of element meshes and its optional
``meshes.json``, and the CRS of the labeled point cloud."""

from __future__ import annotations

import json
from pathlib import Path

from bridgetwin.core.errors import InputFileError
from bridgetwin.core.types import ElementMesh
from bridgetwin.model.ifc import MeshRecord

RECORDS_FILE = "meshes.json"
_DEVIATION_KEYS = ("mean_deviation", "deviation_mean", "mean_distance", "deviation")


def read_mesh_folder(folder: str | Path) -> tuple[list[ElementMesh], dict[tuple[str, int], MeshRecord]]:
    """Every ``*.ply`` mesh in ``folder`` (class and instance from the PLY comment or the
    file name ``<class>_<instance>.ply``), sorted by (class, instance), and the records
    of ``meshes.json`` keyed by (class, instance) when that file is present.

    Raises :class:`InputFileError` naming the folder when it is missing or holds no mesh.
    """
    from bridgetwin.io.mesh import read_mesh

    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(f"{folder}: mesh folder not found; give the mesh stage's output folder")
    files = sorted(folder.glob("*.ply"))
    if not files:
        raise InputFileError(f"{folder}: no .ply meshes in this folder; run `bridgetwin mesh` first")
    meshes = sorted((read_mesh(path) for path in files), key=lambda m: (m.class_name, m.instance))
    return meshes, read_mesh_records(folder / RECORDS_FILE)


def read_mesh_records(path: str | Path) -> dict[tuple[str, int], MeshRecord]:
    """Records of a ``meshes.json`` (a list of objects with class, instance, method,
    watertight, file and a mean deviation in metres); {} when the file does not exist."""
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputFileError(f"{path}: not readable JSON ({error}); re-run the mesh stage") from None
    if isinstance(data, dict):
        data = data.get("meshes", data.get("records", []))
    if not isinstance(data, list):
        raise InputFileError(f"{path}: expected a list of mesh records")
    records = {}
    for item in data:
        record = _record(item, path)
        records[(record.class_name, record.instance)] = record
    return records


def _record(item, path: Path) -> MeshRecord:
    if not isinstance(item, dict):
        raise InputFileError(f"{path}: every mesh record must be a JSON object")
    class_name = item.get("class", item.get("class_name"))
    instance = item.get("instance")
    if not isinstance(class_name, str) or not isinstance(instance, int):
        raise InputFileError(f"{path}: a mesh record lacks 'class' (text) or 'instance' (integer)")
    deviation = None
    for key in _DEVIATION_KEYS:
        value = item.get(key)
        if isinstance(value, dict):
            value = value.get("mean")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            deviation = float(value)
            break
    watertight = item.get("watertight")
    method = item.get("method")
    file = item.get("file")
    return MeshRecord(
        class_name=class_name,
        instance=instance,
        method=str(method) if method is not None else None,
        watertight=bool(watertight) if isinstance(watertight, bool) else None,
        mean_deviation=deviation,
        file=str(file) if file is not None else None,
    )


def cloud_crs(path: str | Path) -> str | None:
    """The CRS identifier stored in a labeled point cloud (LAS/LAZ header), or None for
    formats that do not carry one. Raises :class:`InputFileError` when the file is missing."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: point cloud not found; give the labeled cloud of `bridgetwin segment`")
    if path.suffix.lower() in (".las", ".laz"):
        from bridgetwin.io import las_info

        return las_info(path).crs
    return None
