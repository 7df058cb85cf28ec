"""Element meshes as PLY files: the class and instance ride in the PLY comments."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError
from bridgetwin.core.types import ElementMesh
from bridgetwin.io.atomic import atomic_path


def write_mesh(mesh: ElementMesh, path: str | Path) -> Path:
    """Write ``mesh`` as a binary PLY; returns the path."""
    import trimesh

    path = Path(path)
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    data = trimesh.exchange.ply.export_ply(tm, encoding="binary")
    header_end = data.index(b"element vertex")
    comment = f"comment bridgetwin class={mesh.class_name} instance={mesh.instance}\n".encode()
    with atomic_path(path) as tmp:
        tmp.write_bytes(data[:header_end] + comment + data[header_end:])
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
    return ElementMesh(np.asarray(tm.vertices), np.asarray(tm.faces), class_name, instance)


def _identity(path: Path) -> tuple[str, int]:
    head = path.read_bytes()[:4096]
    for line in head.split(b"\n"):
        if line.startswith(b"comment bridgetwin "):
            fields = dict(item.split("=", 1) for item in line.decode().split()[2:])
            return fields["class"], int(fields["instance"])
        if line.strip() == b"end_header":
            break
    stem, _, number = path.stem.rpartition("_")
    if stem and number.isdigit():
        return stem, int(number)
    return path.stem, 1
