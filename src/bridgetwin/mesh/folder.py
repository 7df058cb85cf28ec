"""A meshes folder: one PLY per instance and ``meshes.json`` listing every instance, the
method, its parameters, time, and for failed instances the reason."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from bridgetwin.core.errors import InputFileError
from bridgetwin.core.names import child_path, is_safe_name
from bridgetwin.core.schema import check_records, read_json_file
from bridgetwin.core.types import ElementMesh
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.mesh import write_mesh
from bridgetwin.mesh.geometry import is_watertight
from bridgetwin.mesh.objects import MeshResult

INDEX = "meshes.json"


@dataclass(frozen=True)
class MeshOutput:
    """The mesh stage's output folder: ``meshes.json`` (the index: one record per
    instance, made or failed) and one ``<class>_<instance>.ply`` per made instance. The
    one place that knows these names: readers ask it for the index and the meshes.

    >>> out = MeshOutput("out/meshes")
    >>> out.index.as_posix(), out.mesh_path({"file": "pier_1.ply"}).as_posix()
    ('out/meshes/meshes.json', 'out/meshes/pier_1.ply')
    """

    folder: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def index(self) -> Path:
        """The index ``meshes.json``."""
        return self.folder / INDEX

    def mesh_path(self, record: dict) -> Path:
        """The PLY file of an index record whose status is ``ok``."""
        return self.folder / record["file"]

    def files(self) -> list[Path]:
        """What a finished run always leaves: the index."""
        return [self.index]

    def read_index(self) -> list[dict]:
        """The checked records of the index (see :func:`read_index`)."""
        return read_index(self.folder)

    def read_meshes(self, records: list[dict] | None = None) -> list[tuple[dict, ElementMesh | None]]:
        """Every index record (or of ``records``) with its mesh, None for a failed instance."""
        from bridgetwin.io.mesh import read_mesh

        records = self.read_index() if records is None else records
        return [(r, read_mesh(self.mesh_path(r)) if r["status"] == "ok" and r.get("file") else None) for r in records]


def result_record(result: MeshResult) -> dict:
    """The JSON object of one instance in ``meshes.json``.

    >>> import tempfile
    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = MeshResult("pier", 1, "partition", ElementMesh(box.vertices, box.faces, "pier", 1), points=800, seconds=0.1)
    >>> record = result_record(pier)
    >>> record["file"], record["status"], record["triangles"], record["watertight"]
    ('pier_1.ply', 'ok', 12, True)
    """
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
        "warnings": list(result.warnings),
    }


def write_results(results: list[MeshResult], folder: str | Path) -> Path:
    """Write each mesh as ``<class>_<instance>.ply`` and the index ``meshes.json``.

    Meshes that the folder's previous index listed and this run did not make are removed,
    so the folder holds exactly what the new index lists.

    >>> import tempfile
    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = MeshResult("pier", 1, "partition", ElementMesh(box.vertices, box.faces, "pier", 1), points=800, seconds=0.1)
    >>> folder = tempfile.mkdtemp()
    >>> write_results([pier], folder).name
    'meshes.json'
    >>> [(record, mesh.class_name) for record, mesh in MeshOutput(folder).read_meshes()][0][1]
    'pier'
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    previous = _listed_files(folder)
    written = set()
    for result in results:
        if result.ok:
            path = child_path(folder, result.name, ".ply", "mesh instance")
            write_mesh(result.mesh, path)
            written.add(path.name)
    index = MeshOutput(folder).index
    with atomic_path(index) as tmp:
        tmp.write_text(json.dumps([result_record(r) for r in results], indent=2))
    for stale in previous - written:
        (folder / stale).unlink(missing_ok=True)
    return index


def _listed_files(folder: Path) -> set[str]:
    """File names the folder's current index lists (none when it is missing or broken)."""
    try:
        return {r["file"] for r in read_index(folder) if r["file"]}
    except InputFileError:
        return set()


#: what every record of ``meshes.json`` must hold
RECORD_SPEC = {"class": str, "instance": int, "status": str, "file": (str, None), "method?": (str, None),
               "watertight?": bool, "error?": (str, None), "params?": dict}


#: the shares of a mesh's surface on its points, from the design and from closing its hull
SURFACE_SPEC = {"points": float, "design": float, "closed": float}


def read_index(folder: str | Path) -> list[dict]:
    """The records of ``meshes.json`` in ``folder``, checked against :data:`RECORD_SPEC`;
    the file of an ``ok`` record must be a safe name inside the folder.

    >>> import tempfile
    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = MeshResult("pier", 1, "partition", ElementMesh(box.vertices, box.faces, "pier", 1), points=800, seconds=0.1)
    >>> folder = tempfile.mkdtemp()
    >>> _ = write_results([pier], folder)
    >>> [(r["class"], r["instance"], r["status"]) for r in read_index(folder)]
    [('pier', 1, 'ok')]
    """
    path = MeshOutput(folder).index
    fix = f"rerun `bridgetwin mesh LABELED -o {folder}`"
    records = check_records(read_json_file(path, "mesh index", fix), RECORD_SPEC, str(path), fix)
    if not records:
        raise InputFileError(f"{path}: lists no instance (the mesh stage never writes an empty index); {fix}")
    for record in records:
        if record["status"] not in ("ok", "failed"):
            raise InputFileError(f"{path}: status {record['status']!r} of {record['class']}_{record['instance']} must be ok or failed; {fix}")
        if record["status"] == "ok" and not is_safe_name(record["file"]):
            raise InputFileError(f"{path}: mesh file {record['file']!r} is not a plain file name in the folder; {fix}")
        surface = (record.get("params") or {}).get("surface")
        if surface is not None:
            check_records([surface], SURFACE_SPEC, f"{path}: surface of {record['class']}_{record['instance']}", fix)
            if not all(0 <= surface[key] <= 1 for key in ("points", "design", "closed")):
                raise InputFileError(f"{path}: surface shares of {record['class']}_{record['instance']} must lie "
                                     f"in [0, 1]; {fix}")
    return records
