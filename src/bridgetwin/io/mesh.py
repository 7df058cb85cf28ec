"""Element meshes as PLY files: the class and instance ride in the PLY comments."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError
from bridgetwin.core.types import MAX_COORDINATE, ElementMesh
from bridgetwin.io.atomic import atomic_path


def write_mesh(mesh: ElementMesh, path: str | Path) -> Path:
    """Write ``mesh`` as a binary PLY with float64 vertices; returns the path.

    Doubles matter: project coordinates of about 2.6e6 m lose up to 0.25 m in float32,
    enough to merge vertices and open a closed shell.
    """
    path = Path(path)
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"comment bridgetwin class={mesh.class_name} instance={mesh.instance}\n"
        f"element vertex {len(mesh.vertices)}\n"
        "property double x\nproperty double y\nproperty double z\n"
        f"element face {len(mesh.faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    faces = np.empty(len(mesh.faces), dtype=[("count", "u1"), ("index", "<i4", (3,))])
    faces["count"] = 3
    faces["index"] = mesh.faces
    with atomic_path(path) as tmp:
        tmp.write_bytes(header + mesh.vertices.astype("<f8").tobytes() + faces.tobytes())
    return path


def read_mesh(path: str | Path) -> ElementMesh:
    """Read a PLY mesh; class and instance come from its comment, else from the file name
    (``<class>_<instance>.ply``)."""
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: mesh file not found")
    try:
        tm = trimesh.load(path, file_type=path.suffix.lstrip(".") or "ply", process=False, force="mesh")
    except Exception as error:  # trimesh raises many types for broken files
        raise InputFileError(f"{path}: not a readable mesh ({error})") from None
    class_name, instance = _identity(path)
    vertices, faces = np.asarray(tm.vertices, dtype=np.float64), np.asarray(tm.faces)
    if len(vertices) and not np.abs(vertices).max() <= MAX_COORDINATE:
        raise InputFileError(
            f"{path}: vertices with NaN, infinite or absurd coordinates (beyond {MAX_COORDINATE:g} m); "
            "mesh the element again"
        )
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise InputFileError(f"{path}: a face refers to a vertex that does not exist; mesh the element again")
    return ElementMesh(vertices, faces, class_name, instance)


def _identity(path: Path) -> tuple[str, int]:
    head = path.read_bytes()[:4096]
    for line in head.split(b"\n"):
        if line.startswith(b"comment bridgetwin "):
            fields = dict(item.partition("=")[::2] for item in line.decode(errors="replace").split()[2:])
            if not fields.get("class") or not fields.get("instance", "").isdigit():
                raise InputFileError(
                    f"{path}: the comment {line.decode(errors='replace').strip()!r} does not name the "
                    "mesh's class=NAME instance=N; fix it or mesh the element again"
                )
            return fields["class"], int(fields["instance"])
        if line.strip() == b"end_header":
            break
    stem, _, number = path.stem.rpartition("_")
    if stem and number.isdigit():
        return stem, int(number)
    return path.stem, 1
