"""Operations on the inspection database: register a bridge and its elements, add, import
and edit defects, attach documents, query with filters, read the state at a date.

Each function works inside the caller's session (one transaction per command); every
change writes an :class:`~bridgetwin.defects.schema.Audit` row with who, when and the
entity's whole state after it.
"""

from __future__ import annotations

import datetime as dt
import math
import mimetypes
import uuid
from dataclasses import dataclass, replace

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session, joinedload, selectinload

from bridgetwin.core.errors import DefectError, StaleVersionError
from bridgetwin.core.types import MAX_COORDINATE
from bridgetwin.defects.catalogue import GRADE_SEVERITY, SEVERITY_GRADE, defect_type
from bridgetwin.defects.files import DocumentStore, IfcElement
from bridgetwin.defects.schema import (
    DOCUMENT_TYPES,
    SEVERITIES,
    STATUSES,
    Audit,
    Bridge,
    Defect,
    Document,
    DocumentVersion,
    Element,
    Inspection,
    utcnow,
)
from bridgetwin.defects.surface import ElementSurfaces

#: Media types a document may have, by document type; anything else is refused.
MEDIA_TYPES = {
    "photo": ("image/jpeg", "image/png", "image/tiff", "image/webp"),
    "report": ("application/pdf", "text/plain", "text/html", "text/markdown",
               "application/vnd.openxmlformats-officedocument.wordprocessingml.document"),
    "drawing": ("application/pdf", "image/png", "image/svg+xml", "image/vnd.dxf", "application/dxf"),
    "measurement": ("text/csv", "application/json", "text/plain", "application/pdf"),
}
#: Largest document accepted, bytes.
MAX_DOCUMENT_BYTES = 50 * 1024 * 1024
#: File signatures checked against the claimed media type (the start of the bytes).
_SIGNATURES = {
    "image/jpeg": (b"\xff\xd8\xff",),
    "image/png": (b"\x89PNG\r\n\x1a\n",),
    "image/tiff": (b"II*\x00", b"MM\x00*"),
    "image/webp": (b"RIFF",),
    "application/pdf": (b"%PDF",),
}


@dataclass(frozen=True)
class DefectInput:
    """A defect as given by a person or an import. Position and normal: metres, project
    CRS; a missing normal is taken from the surface; crack width in mm, length in m."""

    element: str
    type: str
    position: tuple[float, float, float]
    radius: float
    severity: str | None = None
    grade: int | None = None
    normal: tuple[float, float, float] | None = None
    crack_width: float | None = None
    crack_length: float | None = None
    status: str = "open"
    notes: str = ""
    guid: str | None = None
    inspection: int | None = None

    @classmethod
    def from_row(cls, row: dict, where: str) -> DefectInput:
        """A defect from an import row (strings or numbers); ``where`` names the row in
        messages."""

        def number(key, kind=float):
            value = row.get(key)
            if value in (None, ""):
                return None
            try:
                result = kind(value)
            except (TypeError, ValueError):
                raise DefectError(f"{where}: {key} = {value!r} is not a number") from None
            if isinstance(result, float) and not math.isfinite(result):
                raise DefectError(f"{where}: {key} = {value!r} is not finite")
            return result

        normal = None
        if any(row.get(k) not in (None, "") for k in ("nx", "ny", "nz")):
            normal = tuple(number(k) or 0.0 for k in ("nx", "ny", "nz"))
        position = tuple(number(k) for k in ("x", "y", "z"))
        if any(v is None for v in position):
            raise DefectError(f"{where}: x, y and z are required")
        radius = number("radius")
        if radius is None:
            raise DefectError(f"{where}: radius is required")
        return cls(
            element=str(row.get("element", "")).strip(), type=str(row.get("type", "")).strip(),
            position=position, radius=radius, severity=row.get("severity") or None,
            grade=number("grade", int), normal=normal, crack_width=number("crack_width"),
            crack_length=number("crack_length"), status=row.get("status") or "open",
            notes=str(row.get("notes") or ""), guid=row.get("guid") or None, inspection=number("inspection", int),
        )


@dataclass(frozen=True)
class DefectFilter:
    """Filters of ``defects list``; None = any. Dates are inclusive (UTC)."""

    type: str | None = None
    severity: str | None = None
    element: str | None = None
    status: str | None = None
    created_from: dt.datetime | None = None
    created_to: dt.datetime | None = None
    modified_from: dt.datetime | None = None
    modified_to: dt.datetime | None = None
    version: int | None = None


@dataclass(frozen=True)
class DocumentFilter:
    """Filters of ``defects docs``; None = any. ``version`` keeps documents that have that
    version; dates are inclusive (UTC)."""

    type: str | None = None
    created_from: dt.datetime | None = None
    created_to: dt.datetime | None = None
    modified_from: dt.datetime | None = None
    modified_to: dt.datetime | None = None
    version: int | None = None


# --- bridges and elements ----------------------------------------------------------------


def register_bridge(session: Session, name: str, ifc_path: str | None, elements: list[IfcElement], who: str) -> Bridge:
    """Record a bridge and its elements (new elements added, known ones renamed); running
    it again on the same model changes nothing."""
    bridge = session.scalar(select(Bridge).where(Bridge.name == name))
    if bridge is None:
        bridge = Bridge(name=name, ifc_path=ifc_path)
        session.add(bridge)
        session.flush()
        _audit(session, who, "bridge", name, "create", {"name": name, "ifc_path": ifc_path})
    elif ifc_path and bridge.ifc_path != ifc_path:
        bridge.ifc_path = ifc_path
        _audit(session, who, "bridge", name, "update", {"name": name, "ifc_path": ifc_path})
    known = {e.global_id: e for e in session.scalars(select(Element).where(Element.bridge_id == bridge.id))}
    for item in elements:
        row = known.get(item.global_id)
        if row is None:
            other = session.scalar(select(Element).where(Element.global_id == item.global_id))
            if other is not None:
                raise DefectError(f"element {item.global_id} already belongs to bridge {other.bridge.name!r}")
            session.add(Element(bridge_id=bridge.id, global_id=item.global_id, ifc_class=item.ifc_class, name=item.name))
            _audit(session, who, "element", item.global_id, "create", {"class": item.ifc_class, "name": item.name})
        elif (row.ifc_class, row.name) != (item.ifc_class, item.name):
            row.ifc_class, row.name = item.ifc_class, item.name
            _audit(session, who, "element", item.global_id, "update", {"class": item.ifc_class, "name": item.name})
    session.flush()
    return bridge


def the_bridge(session: Session) -> Bridge:
    """The one bridge of the database."""
    bridges = list(session.scalars(select(Bridge)))
    if not bridges:
        raise DefectError("database: no bridge recorded; run `bridgetwin defects init --ifc bridge.ifc` first")
    return bridges[0]


def element_by_guid(session: Session, global_id: str) -> Element:
    element = session.scalar(select(Element).where(Element.global_id == global_id))
    if element is None:
        raise DefectError(f"element: unknown IFC GlobalId {global_id!r}; `bridgetwin defects init --ifc` records a model's elements")
    return element


# --- inspections -------------------------------------------------------------------------


def add_inspection(session: Session, date: dt.date, inspector: str, kind: str, who: str) -> Inspection:
    """Record an inspection of the bridge (routine / principal / special)."""
    from bridgetwin.defects.schema import INSPECTION_KINDS

    if kind not in INSPECTION_KINDS:
        raise DefectError(f"--kind: {kind!r} is not one of {', '.join(INSPECTION_KINDS)}")
    if not inspector.strip():
        raise DefectError("--inspector: name the inspector")
    inspection = Inspection(bridge_id=the_bridge(session).id, date=date, inspector=inspector.strip(), kind=kind)
    session.add(inspection)
    session.flush()
    _audit(session, who, "inspection", str(inspection.id), "create",
           {"date": date.isoformat(), "inspector": inspection.inspector, "kind": kind})
    return inspection


def inspection_end(session: Session, inspection_id: int) -> dt.datetime:
    """The last moment of the day of inspection ``inspection_id`` (UTC): the state of the
    defects "at the date of the inspection" is the state then."""
    inspection = session.get(Inspection, inspection_id)
    if inspection is None:
        raise DefectError(f"--at-inspection: no inspection {inspection_id}")
    return dt.datetime.combine(inspection.date, dt.time.max)


# --- defects -----------------------------------------------------------------------------


#: metres; a defect's radius of influence beyond this covers more than any bridge
MAX_RADIUS = 1000.0


def _checked(item: DefectInput, where: str) -> DefectInput:
    kind = defect_type(item.type)
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in item.position):
        raise DefectError(
            f"{where}: position {item.position} must be three finite coordinates within {MAX_COORDINATE:g} m "
            "(project CRS, metres)"
        )
    if item.normal is not None and not (all(math.isfinite(v) for v in item.normal) and any(item.normal)):
        raise DefectError(f"{where}: normal {item.normal} must be a finite vector other than 0,0,0")
    if not (0 < item.radius <= MAX_RADIUS):
        raise DefectError(f"{where}: radius must be a number of metres > 0 and <= {MAX_RADIUS:g}, got {item.radius}")
    severity, grade = item.severity, item.grade
    if severity is not None and severity not in SEVERITIES:
        raise DefectError(f"{where}: severity {severity!r} is not one of {', '.join(SEVERITIES)}")
    if grade is not None and grade not in GRADE_SEVERITY:
        raise DefectError(f"{where}: grade {grade} is not a KUBA condition grade 1-5")
    if severity is None and grade is None:
        raise DefectError(f"{where}: give a severity (low/medium/high) or a condition grade 1-5")
    severity = severity or GRADE_SEVERITY[grade]
    grade = grade or SEVERITY_GRADE[severity]
    if item.status not in STATUSES:
        raise DefectError(f"{where}: status {item.status!r} is not one of {', '.join(STATUSES)}")
    if not kind.crack and (item.crack_width is not None or item.crack_length is not None):
        raise DefectError(f"{where}: crack width/length only apply to type 'crack', not {item.type!r}")
    for name in ("crack_width", "crack_length"):
        value = getattr(item, name)
        if value is not None and not (value >= 0 and math.isfinite(value)):
            raise DefectError(f"{where}: {name} must be >= 0, got {value}")
    if item.guid is not None:
        try:
            uuid.UUID(item.guid)
        except ValueError:
            raise DefectError(f"{where}: guid {item.guid!r} is not a UUID") from None
    return replace(item, severity=severity, grade=grade)


def add_defect(session: Session, item: DefectInput, who: str, surfaces: ElementSurfaces, where: str = "defect") -> Defect:
    """Add one defect after checking it against the catalogue and its element's surface:
    a position farther than its radius from the element's surface is refused, a nearer one
    is moved onto the surface (the nearest point), where the defect is."""
    item = _checked(item, where)
    element = element_by_guid(session, item.element)
    if item.element not in surfaces:
        raise DefectError(f"{where}: element {item.element} has no geometry in the model to place a defect on")
    hit = surfaces.nearest(item.element, np.asarray(item.position))
    if hit.distance > item.radius:
        raise DefectError(
            f"{where}: position is {hit.distance:.3f} m off the surface of element {item.element}, more than its "
            f"radius {item.radius} m; check the coordinates (project CRS, metres)"
        )
    normal = np.asarray(item.normal if item.normal is not None else hit.normal, dtype=np.float64)
    length = float(np.linalg.norm(normal))
    if not length > 0:
        raise DefectError(f"{where}: normal must not be zero")
    normal = normal / length
    if item.inspection is not None and session.get(Inspection, item.inspection) is None:
        raise DefectError(f"{where}: no inspection {item.inspection}; `bridgetwin defects inspection` records one")
    guid = item.guid or str(uuid.uuid4())
    if session.scalar(select(Defect.id).where(Defect.guid == guid)) is not None:
        raise DefectError(f"{where}: a defect with guid {guid} exists already")
    now = utcnow()
    defect = Defect(
        guid=guid, element_id=element.id, type=item.type, severity=item.severity, grade=item.grade,
        x=float(hit.point[0]), y=float(hit.point[1]), z=float(hit.point[2]),
        nx=float(normal[0]), ny=float(normal[1]), nz=float(normal[2]), radius=float(item.radius),
        crack_width=item.crack_width, crack_length=item.crack_length, status=item.status, notes=item.notes,
        created=now, modified=now, created_by=who, inspection_id=item.inspection,
    )
    defect.element = element
    session.add(defect)
    session.flush()
    _audit(session, who, "defect", guid, "create", defect_dict(defect), now)
    return defect


#: Fields of a defect that ``edit_defect`` may change.
EDITABLE = ("type", "severity", "grade", "status", "notes", "radius", "crack_width", "crack_length")


def edit_defect(session: Session, guid: str, version: int, changes: dict, who: str) -> Defect:
    """Change fields of defect ``guid`` that the editor saw at ``version``; a defect changed
    meanwhile (another version) is refused, nothing is written."""
    defect = defect_by_guid(session, guid)
    if defect.version != version:
        raise StaleVersionError(f"defect {guid}: is at version {defect.version}, the edit was made on version {version}; reload it and edit again")
    unknown = set(changes) - set(EDITABLE)
    if unknown:
        raise DefectError(f"defect {guid}: cannot edit {', '.join(sorted(unknown))}; editable: {', '.join(EDITABLE)}")
    current = DefectInput(
        element=defect.element.global_id, type=defect.type, position=(defect.x, defect.y, defect.z), radius=defect.radius,
        severity=defect.severity, grade=defect.grade, crack_width=defect.crack_width, crack_length=defect.crack_length,
        status=defect.status, notes=defect.notes,
    )
    updated = replace(current, **changes)
    if "grade" in changes and "severity" not in changes:
        updated = replace(updated, severity=None)
    if "severity" in changes and "grade" not in changes:
        updated = replace(updated, grade=None)
    updated = _checked(updated, f"defect {guid}")
    for name in EDITABLE:
        setattr(defect, name, getattr(updated, name))
    defect.modified = utcnow()
    session.flush()  # the version_id_col guard: UPDATE ... WHERE version = seen
    _audit(session, who, "defect", guid, "update", defect_dict(defect), defect.modified)
    return defect


def defect_by_guid(session: Session, guid: str) -> Defect:
    defect = session.scalar(select(Defect).where(Defect.guid == guid).options(selectinload(Defect.element)))
    if defect is None:
        raise DefectError(f"defect: no defect with guid {guid!r}; `bridgetwin defects list` shows them")
    return defect


def list_defects(session: Session, where: DefectFilter = DefectFilter()) -> list[Defect]:
    """Defects matching every filter, oldest first."""
    query = select(Defect).join(Element).options(selectinload(Defect.element)).order_by(Defect.id)
    if where.type is not None:
        defect_type(where.type)
        query = query.where(Defect.type == where.type)
    if where.severity is not None:
        query = query.where(Defect.severity == where.severity)
    if where.element is not None:
        query = query.where(Element.global_id == where.element)
    if where.status is not None:
        query = query.where(Defect.status == where.status)
    if where.version is not None:
        query = query.where(Defect.version == where.version)
    query = _dated(query, Defect, where)
    return list(session.scalars(query))


def _dated(query, table, where):
    if where.created_from is not None:
        query = query.where(table.created >= where.created_from)
    if where.created_to is not None:
        query = query.where(table.created <= where.created_to)
    if where.modified_from is not None:
        query = query.where(table.modified >= where.modified_from)
    if where.modified_to is not None:
        query = query.where(table.modified <= where.modified_to)
    return query


def defect_dict(defect: Defect) -> dict:
    """A defect as plain JSON-able data (what ``list --json`` prints and the audit keeps)."""
    return {
        "guid": defect.guid, "element": defect.element.global_id, "type": defect.type,
        "severity": defect.severity, "grade": defect.grade,
        "position": [defect.x, defect.y, defect.z], "normal": [defect.nx, defect.ny, defect.nz],
        "radius": defect.radius, "crack_width": defect.crack_width, "crack_length": defect.crack_length,
        "status": defect.status, "notes": defect.notes, "created": defect.created.isoformat(),
        "modified": defect.modified.isoformat(), "created_by": defect.created_by, "version": defect.version,
        "inspection": defect.inspection_id,
    }


# --- documents ---------------------------------------------------------------------------


def media_type_of(filename: str, data: bytes, document_type: str) -> str:
    """The media type of an upload, from its name and checked against its first bytes and
    the document type; a file that is not what it claims is refused."""
    if document_type not in DOCUMENT_TYPES:
        raise DefectError(f"--type: {document_type!r} is not one of {', '.join(DOCUMENT_TYPES)}")
    media = mimetypes.guess_type(filename)[0] or ""
    if filename.lower().endswith(".dxf"):
        media = "image/vnd.dxf"
    if media not in MEDIA_TYPES[document_type]:
        allowed = ", ".join(MEDIA_TYPES[document_type])
        raise DefectError(f"{filename}: a {document_type} must be one of {allowed}, this is {media or 'unknown'}")
    signatures = _SIGNATURES.get(media)
    if signatures and not any(data.startswith(s) for s in signatures):
        raise DefectError(f"{filename}: the content is not {media} as its name says")
    if media.startswith("text/") or media in ("application/json", "image/svg+xml"):
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            raise DefectError(f"{filename}: a {media} file must be UTF-8 text") from None
    return media


def attach_document(
    session: Session, store: DocumentStore, defect_guid: str, filename: str, data: bytes, document_type: str,
    who: str, title: str | None = None, document_guid: str | None = None,
) -> DocumentVersion:
    """Store ``data`` and record it as a document of defect ``defect_guid`` (version 1), or
    as the next version of ``document_guid``. Checked for type and size first."""
    if len(data) > MAX_DOCUMENT_BYTES:
        raise DefectError(f"{filename}: {len(data)} bytes is more than the {MAX_DOCUMENT_BYTES} a document may have")
    if not data:
        raise DefectError(f"{filename}: the file is empty")
    base = filename.replace("\\", "/").rsplit("/", 1)[-1][:300] or "document"
    media = media_type_of(base, data, document_type)
    defect = defect_by_guid(session, defect_guid)
    now = utcnow()
    if document_guid is None:
        document = Document(guid=str(uuid.uuid4()), defect_id=defect.id, type=document_type, title=title or base,
                            created=now, modified=now, version=1)
        session.add(document)
        session.flush()
        number = 1
    else:
        document = session.scalar(select(Document).where(Document.guid == document_guid).with_for_update())
        if document is None or document.defect_id != defect.id:
            raise DefectError(f"document: no document {document_guid!r} on defect {defect_guid}")
        if document.type != document_type:
            raise DefectError(f"document {document_guid}: is a {document.type}, not a {document_type}")
        number = document.version + 1
        document.version, document.modified = number, now
        if title:
            document.title = title
    sha = store.put(data)
    row = DocumentVersion(document_id=document.id, version=number, sha256=sha, filename=base, size=len(data),
                          media_type=media, created=now, author=who)
    session.add(row)
    session.flush()
    _audit(session, who, "document", document.guid, "create" if number == 1 else "update",
           {"defect": defect_guid, "type": document_type, "title": document.title, "version": number, "sha256": sha,
            "filename": base}, now)
    return row


def documents_of(session: Session, defect_guid: str, where: DocumentFilter = DocumentFilter()) -> list[Document]:
    """The documents of one defect matching every filter, with their versions (one query;
    a second only when nothing matched, to tell an unknown defect from one without)."""
    query = (select(Document).join(Defect, Document.defect_id == Defect.id).where(Defect.guid == defect_guid)
             .options(joinedload(Document.versions)).order_by(Document.id))
    if where.type is not None:
        if where.type not in DOCUMENT_TYPES:
            raise DefectError(f"--type: {where.type!r} is not one of {', '.join(DOCUMENT_TYPES)}")
        query = query.where(Document.type == where.type)
    if where.version is not None:
        query = query.where(Document.version >= where.version)
    query = _dated(query, Document, where)
    documents = list(session.scalars(query).unique())
    if not documents and session.scalar(select(Defect.id).where(Defect.guid == defect_guid)) is None:
        raise DefectError(f"defect: no defect with guid {defect_guid!r}; `bridgetwin defects list` shows them")
    return documents


def documents_by_defect(session: Session, defect_ids: list[int]) -> dict[str, list[dict]]:
    """``{defect guid: [document dicts]}`` of many defects in two queries."""
    query = (select(Document, Defect.guid).join(Defect).where(Document.defect_id.in_(defect_ids))
             .options(selectinload(Document.versions)).order_by(Document.id))
    result: dict[str, list[dict]] = {}
    for document, guid in session.execute(query):
        result.setdefault(guid, []).append(document_dict(document))
    return result


def document_version(session: Session, document_guid: str, version: int | None = None) -> DocumentVersion:
    """One version (the newest when None) of a document."""
    document = session.scalar(select(Document).where(Document.guid == document_guid))
    if document is None:
        raise DefectError(f"document: no document {document_guid!r}")
    number = version or document.version
    row = session.scalar(select(DocumentVersion).where(DocumentVersion.document_id == document.id, DocumentVersion.version == number))
    if row is None:
        raise DefectError(f"document {document_guid}: has no version {number} (newest is {document.version})")
    return row


def document_dict(document: Document) -> dict:
    return {
        "guid": document.guid, "type": document.type, "title": document.title,
        "created": document.created.isoformat(), "modified": document.modified.isoformat(), "version": document.version,
        "versions": [
            {"version": v.version, "sha256": v.sha256, "filename": v.filename, "size": v.size,
             "media_type": v.media_type, "created": v.created.isoformat(), "author": v.author}
            for v in document.versions
        ],
    }


# --- audit -------------------------------------------------------------------------------


def _audit(session: Session, who: str, entity: str, guid: str, action: str, data: dict | None, at: dt.datetime | None = None) -> None:
    session.add(Audit(at=at or utcnow(), who=who, entity=entity, guid=guid, action=action, data=data))


def state_at(session: Session, when: dt.datetime, entity: str = "defect") -> dict[str, dict]:
    """``{guid: state}`` of every ``entity`` as it was at ``when`` (UTC), read back from the
    audit log: the last change at or before that time, deleted ones left out."""
    rows = session.execute(
        select(Audit.guid, Audit.action, Audit.data).where(Audit.entity == entity, Audit.at <= when).order_by(Audit.at, Audit.id)
    )
    state: dict[str, dict] = {}
    for guid, action, data in rows:
        if action == "delete":
            state.pop(guid, None)
        else:
            state[guid] = data
    return state


def history(session: Session, guid: str) -> list[Audit]:
    """Every recorded change of the entity ``guid``, oldest first."""
    return list(session.scalars(select(Audit).where(Audit.guid == guid).order_by(Audit.at, Audit.id)))
