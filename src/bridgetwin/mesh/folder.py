"""A meshes folder: one PLY per instance and ``meshes.json`` listing every instance, the
method, its parameters, time, and for failed instances the reason."""

from __future__ import annotations

import json
from pathlib import Path

from bridgetwin.core.errors import InputFileError
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.mesh import write_mesh
from bridgetwin.mesh.geometry import is_watertight
from bridgetwin.mesh.stage import MeshResult

INDEX = "meshes.json"


def result_record(result: MeshResult) -> dict:
    """The JSON object of one instance in ``meshes.json``."""
    return {
        "class": result.class_name,
        "instance": result.instance,
        "method": result.method,
        "file": f"{result.name}.ply" if result.ok else None,
        "status": "ok" if result.ok else "failed",
        "error": result.error,
        "points": result.points,
        "triangles": int(len(result.mesh.faces)) if result.ok else 0,
        "watertight": bool(is_watertight(result.mesh)) if result.ok else False,
        "seconds": round(result.seconds, 4),
        "params": result.params,
    }


def write_results(results: list[MeshResult], folder: str | Path) -> Path:
    """Write each mesh as ``<class>_<instance>.ply`` and the index ``meshes.json``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for result in results:
        if result.ok:
            write_mesh(result.mesh, folder / f"{result.name}.ply")
    index = folder / INDEX
    with atomic_path(index) as tmp:
        tmp.write_text(json.dumps([result_record(r) for r in results], indent=2))
    return index


def read_index(folder: str | Path) -> list[dict]:
    """The records of ``meshes.json`` in ``folder``."""
    path = Path(folder) / INDEX
    if not path.is_file():
        raise InputFileError(f"{path}: not found; write the meshes with `bridgetwin mesh LABELED -o {folder}`")
    try:
        records = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputFileError(f"{path}: broken JSON ({error}); rerun `bridgetwin mesh`") from None
    if not isinstance(records, list):
        raise InputFileError(f"{path}: expected a JSON list of instances; rerun `bridgetwin mesh`")
    return records
