"""File access of the defects stage: element meshes read from the IFC model, the
content-addressed document store, and CSV/JSON defect imports.

Documents are stored under ``PROJECT/documents/<sha256[:2]>/<sha256>``: the name is the
content's hash, never a name a user gave, so no upload can escape its folder and two
uploads of the same bytes share one file.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import DefectError, InputFileError

#: Columns a CSV import must have; the rest are optional (see docs/defects.md).
REQUIRED_COLUMNS = ("element", "type", "x", "y", "z", "radius")
OPTIONAL_COLUMNS = ("guid", "severity", "grade", "nx", "ny", "nz", "crack_width", "crack_length", "status", "notes",
                    "inspection")


@dataclass(frozen=True)
class IfcElement:
    """An element of the model as the database records it."""

    global_id: str
    ifc_class: str
    name: str | None


def read_ifc_elements(path: Path) -> tuple[str, list[IfcElement]]:
    """(bridge name, every IfcElement with a body) of the IFC file ``path``; features are
    left out (they are defects, not elements)."""
    model = _open_ifc(path)
    bridges = model.by_type("IfcBridge") or model.by_type("IfcProject")
    name = bridges[0].Name or Path(path).stem
    elements = [
        IfcElement(e.GlobalId, e.is_a(), e.Name)
        for e in model.by_type("IfcElement")
        if not e.is_a("IfcFeatureElement") and e.Representation is not None
    ]
    return name, elements


def _open_ifc(path: Path):
    import ifcopenshell

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: IFC file not found")
    try:
        return ifcopenshell.open(str(path))
    except Exception as error:  # ifcopenshell raises plain errors for unreadable files
        raise InputFileError(f"{path}: not a readable IFC file ({error})") from error


GEOMETRY_LIBRARY = "hybrid-cgal-simple-opencascade"


def local_to_project(model) -> np.ndarray:
    """(4, 4) float64: the model's local engineering frame to the project CRS (its
    IfcMapConversion; identity without one)."""
    import ifcopenshell.util.geolocation as geolocation

    return np.asarray(geolocation.auto_local2global(model, np.eye(4)), dtype=np.float64)


def element_meshes(model, global_ids: list[str] | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{GlobalId: (vertices (V, 3) float64 metres project CRS, faces (F, 3) int64)}`` of
    the bodies of ``global_ids`` (all elements but features when None) in an open IFC
    ``model``."""
    import ifcopenshell.geom

    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    to_project = local_to_project(model)
    wanted = model.by_type("IfcElement") if global_ids is None else [model.by_guid(g) for g in global_ids]
    meshes = {}
    for element in wanted:
        if element is None or element.Representation is None or (global_ids is None and element.is_a("IfcFeatureElement")):
            continue
        # The simple CGAL kernel reads triangulated bodies as they are; OpenCASCADE's
        # sewing of them takes seconds per element and changes nothing.
        shape = ifcopenshell.geom.create_shape(settings, element, geometry_library=GEOMETRY_LIBRARY)
        vertices = np.asarray(shape.geometry.verts, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(shape.geometry.faces, dtype=np.int64).reshape(-1, 3)
        vertices = vertices @ to_project[:3, :3].T + to_project[:3, 3]
        meshes[element.GlobalId] = (vertices, faces)
    return meshes


def open_ifc(path: Path):
    """The IFC file at ``path``, opened; :class:`InputFileError` if it cannot be read."""
    return _open_ifc(path)


# --- documents ---------------------------------------------------------------------------


class DocumentStore:
    """Content-addressed files under ``root``."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def path_of(self, sha256: str) -> Path:
        """Where the content with hash ``sha256`` lives; refuses anything but a hex hash, so
        no name can point outside ``root``."""
        if len(sha256) != 64 or any(c not in "0123456789abcdef" for c in sha256):
            raise DefectError(f"document: {sha256!r} is not a content hash")
        return self.root / sha256[:2] / sha256

    def put(self, data: bytes) -> str:
        """Store ``data``; returns its SHA-256. Written to a temporary file and renamed, so a
        concurrent writer of the same bytes never sees half a file."""
        sha = hashlib.sha256(data).hexdigest()
        target = self.path_of(sha)
        if target.exists():
            return sha
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.parent / f".{sha}.{secrets.token_hex(6)}.tmp"
        with open(tmp, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
        return sha

    def get(self, sha256: str) -> bytes:
        path = self.path_of(sha256)
        if not path.is_file():
            raise DefectError(f"document {sha256}: file missing from {self.root}")
        return path.read_bytes()


def read_document(path: Path) -> bytes:
    """The bytes of a file to attach."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: file to attach not found")
    return path.read_bytes()


# --- imports -----------------------------------------------------------------------------


def read_defect_rows(path: Path) -> list[dict]:
    """Rows of a defect import (CSV with a header, or JSON: a list of objects or
    ``{"defects": [...]}``), as dicts of strings/numbers. A CSV without a required column
    is refused before any row is read."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: import file not found")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        with open(path, newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            header = [h.strip() for h in (reader.fieldnames or [])]
            missing = [c for c in REQUIRED_COLUMNS if c not in header]
            if missing:
                raise InputFileError(f"{path}: missing column(s) {', '.join(missing)}; a defect CSV needs {', '.join(REQUIRED_COLUMNS)} (see docs/defects.md)")
            unknown = [c for c in header if c not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
            if unknown:
                raise InputFileError(f"{path}: unknown column(s) {', '.join(unknown)} (see docs/defects.md)")
            return [{k.strip(): v for k, v in row.items() if v not in (None, "")} for row in reader]
    if suffix == ".json":
        try:
            data = json.loads(path.read_text("utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise InputFileError(f"{path}: not valid JSON ({error})") from error
        rows = data.get("defects") if isinstance(data, dict) else data
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise InputFileError(f"{path}: expected a list of defect objects or {{\"defects\": [...]}}")
        for number, row in enumerate(rows, 1):
            missing = [c for c in REQUIRED_COLUMNS if c not in row]
            if missing:
                raise InputFileError(f"{path}: defect {number} lacks {', '.join(missing)} (see docs/defects.md)")
        return rows
    raise InputFileError(f"{path}: import a .csv or .json file")
