"""The front door of the defects stage: one :class:`DefectProject` per project folder
(database URL, document store, model), one method per command, each in one transaction.

>>> project = DefectProject(Path("demo"), who="inspector")           # doctest: +SKIP
>>> project.init(Path("demo/out/bridge.ifc"))                        # doctest: +SKIP
>>> project.add(DefectInput(element="...", type="crack", position=(x, y, z), radius=0.2, grade=3))  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import datetime as dt
import getpass
import os
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import DefectError
from bridgetwin.defects import files, store
from bridgetwin.defects.database import Database, open_database
from bridgetwin.defects.schema import Element
from bridgetwin.defects.store import DefectFilter, DefectInput, DocumentFilter
from bridgetwin.defects.surface import ElementSurfaces

DOCUMENTS_FOLDER = "documents"


def default_user() -> str:
    """Who a CLI change is recorded as: $BRIDGETWIN_USER, else the login name."""
    return os.environ.get("BRIDGETWIN_USER") or getpass.getuser()


class DefectProject:
    """A project folder: its database (SQLite file inside it unless ``url`` is given) and
    its document store ``PROJECT/documents``."""

    def __init__(self, folder: Path, url: str | None = None, who: str | None = None, *, create: bool = False):
        self.folder = Path(folder)
        self.who = who or default_user()
        self.database: Database = open_database(self.folder, url, create=create)
        self.documents = files.DocumentStore(self.folder / DOCUMENTS_FOLDER)
        self._surfaces: ElementSurfaces | None = None

    def close(self) -> None:
        self.database.dispose()

    def acting_as(self, who: str) -> DefectProject:
        """The same project (database, store, cached surfaces) recording changes as ``who``."""
        clone = copy.copy(self)
        clone.who = who
        return clone

    def load_surfaces(self) -> None:
        """Read every element's surface once, for many later additions (the web app)."""
        if self._surfaces is None:
            self.surfaces()

    def __enter__(self) -> DefectProject:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- model --------------------------------------------------------------------------

    def init(self, ifc: Path | None) -> tuple[str, int]:
        """Record the bridge and the elements of the IFC ``ifc`` (path kept relative to the
        project folder when inside it). Returns (bridge name, element count)."""
        if ifc is None:
            return "", 0
        name, elements = files.read_ifc_elements(ifc)
        with self.database.transaction() as session:
            store.register_bridge(session, name, self._relative(ifc), elements, self.who)
        return name, len(elements)

    def _relative(self, path: Path) -> str:
        path = Path(path).resolve()
        try:
            return str(path.relative_to(self.folder.resolve()))
        except ValueError:
            return str(path)

    def ifc_path(self, ifc: Path | None = None) -> Path:
        """The model defects are placed on: ``ifc`` or the one recorded by ``init``."""
        if ifc is not None:
            return Path(ifc)
        with self.database.transaction(write=False) as session:
            recorded = store.the_bridge(session).ifc_path
        if not recorded:
            raise DefectError("database: no IFC model recorded; pass --ifc or run `bridgetwin defects init --ifc`")
        path = Path(recorded)
        return path if path.is_absolute() else self.folder / path

    def surfaces(self, ifc: Path | None = None, global_ids: list[str] | None = None) -> ElementSurfaces:
        """Element surfaces of the model (cached for the whole model when no ids given)."""
        if global_ids is None and self._surfaces is not None and ifc is None:
            return self._surfaces
        model = files.open_ifc(self.ifc_path(ifc))
        surfaces = ElementSurfaces(files.element_meshes(model, global_ids))
        if global_ids is None and ifc is None:
            self._surfaces = surfaces
        return surfaces

    # --- defects ------------------------------------------------------------------------

    def add(self, item: DefectInput, ifc: Path | None = None) -> dict:
        """Add one defect; returns it as a dict."""
        surfaces = self._surfaces or self.surfaces(ifc, self._known_ids([item.element]))
        with self.database.transaction() as session:
            return store.defect_dict(store.add_defect(session, item, self.who, surfaces))

    def _known_ids(self, global_ids: list[str]) -> list[str]:
        # Unknown ids are reported by the store with the right message; here they are
        # only left out of the geometry that is read.
        from sqlalchemy import select

        with self.database.transaction(write=False) as session:
            return list(session.scalars(select(Element.global_id).where(Element.global_id.in_(set(global_ids)))))

    def import_file(self, path: Path, ifc: Path | None = None) -> list[dict]:
        """Add every defect of a CSV/JSON file, all or none."""
        rows = files.read_defect_rows(path)
        items = [DefectInput.from_row(row, f"{path}: row {number}") for number, row in enumerate(rows, 1)]
        surfaces = self._surfaces or self.surfaces(ifc, self._known_ids([item.element for item in items]))
        with self.database.transaction() as session:
            return [
                store.defect_dict(store.add_defect(session, item, self.who, surfaces, f"{path}: row {number}"))
                for number, item in enumerate(items, 1)
            ]

    def add_inspection(self, date: dt.date, inspector: str, kind: str) -> int:
        """Record an inspection; returns its id."""
        with self.database.transaction() as session:
            return store.add_inspection(session, date, inspector, kind, self.who).id

    def inspection_end(self, inspection_id: int) -> dt.datetime:
        with self.database.transaction(write=False) as session:
            return store.inspection_end(session, inspection_id)

    def edit(self, guid: str, version: int, changes: dict) -> dict:
        with self.database.transaction() as session:
            return store.defect_dict(store.edit_defect(session, guid, version, changes, self.who))

    def list(self, where: DefectFilter = DefectFilter(), at: dt.datetime | None = None) -> list[dict]:
        """Defects matching ``where``; with ``at``, as they were at that time (audit log)."""
        with self.database.transaction(write=False) as session:
            if at is None:
                return [store.defect_dict(d) for d in store.list_defects(session, where)]
            return [state for state in store.state_at(session, at).values() if _matches(state, where)]

    def apply(self, ifc: Path, output: Path):
        """Write the defects of the database into the model ``ifc`` as features, saved to
        ``output`` (atomically); applying again to its own output updates in place."""
        from bridgetwin.defects.ifc import apply_defects, relative_locator
        from bridgetwin.io.atomic import atomic_path

        model = files.open_ifc(ifc)
        with self.database.transaction(write=False) as session:
            defects = store.list_defects(session)
            rows = [store.defect_dict(d) for d in defects]
            documents = store.documents_by_defect(session, [d.id for d in defects])
        result = apply_defects(model, rows, documents, relative_locator(self.documents.root, output))
        if Path(output).suffix.lower() != ".ifc":
            raise DefectError(f"{output}: the output must be an .ifc file")
        with atomic_path(output) as tmp:
            model.write(str(tmp))
        return result

    def history(self, guid: str) -> list[dict]:
        """Every recorded change of the defect, document or user ``guid``: who, when, what."""
        with self.database.transaction(write=False) as session:
            return [{"at": a.at.isoformat(), "who": a.who, "entity": a.entity, "action": a.action, "data": a.data}
                    for a in store.history(session, guid)]

    # --- BCF ----------------------------------------------------------------------------

    def export_bcf(self, path: Path, version: str = "2.1", where: DefectFilter = DefectFilter()) -> int:
        """Write the defects matching ``where`` as BCF topics; returns how many."""
        from sqlalchemy import select

        from bridgetwin.defects.bcf import export_topics

        model = files.open_ifc(self.ifc_path())
        to_local = np.linalg.inv(files.local_to_project(model))
        with self.database.transaction(write=False) as session:
            rows = [store.defect_dict(d) for d in store.list_defects(session, where)]
            names = {g: n or g for g, n in session.execute(select(Element.global_id, Element.name))}
            bridge = store.the_bridge(session).name
        return export_topics(rows, path, version, bridge, to_local, self.who, names)

    def import_bcf(self, path: Path) -> tuple[int, int]:
        """Read BCF topics: known defects get the topic's status, severity and notes; new
        topics become defects on their selected element where the view ray hits it.
        All or nothing; returns (added, updated)."""
        from bridgetwin.defects.bcf import DEFAULT_RADIUS, read_topics

        model = files.open_ifc(self.ifc_path())
        topics = read_topics(path, files.local_to_project(model))
        added = updated = 0
        with self.database.transaction() as session:
            known = {d.guid: d for d in store.list_defects(session)}
            new = [t for t in topics if t.guid not in known]
            ids = sorted({t.element for t in new if t.element})
            surfaces = ElementSurfaces(files.element_meshes(model, [g for g in ids if _in_model(model, g)])) if new else None
            for topic in topics:
                where = f"{path}: topic {topic.guid}"
                defect = known.get(topic.guid)
                if defect is not None:
                    changes = {}
                    if topic.status and topic.status != defect.status:
                        changes["status"] = topic.status
                    if topic.severity and topic.severity != defect.severity:
                        changes["severity"] = topic.severity
                    if topic.notes != defect.notes:
                        changes["notes"] = topic.notes
                    if changes:
                        store.edit_defect(session, topic.guid, defect.version, changes, self.who)
                        updated += 1
                    continue
                if topic.element is None or topic.camera is None:
                    raise DefectError(f"{where}: a new defect needs a viewpoint selecting its element")
                store.element_by_guid(session, topic.element)
                if topic.element not in surfaces:
                    raise DefectError(f"{where}: element {topic.element} has no geometry in the model")
                hit = surfaces.ray_hit(topic.element, *topic.camera)
                if hit is None:
                    raise DefectError(f"{where}: the viewpoint does not look at element {topic.element}")
                item = DefectInput(element=topic.element, type=topic.type, position=tuple(hit.point),
                                   radius=topic.radius or DEFAULT_RADIUS, severity=topic.severity, grade=topic.grade,
                                   status=topic.status or "open", notes=topic.notes, guid=topic.guid)
                store.add_defect(session, item, self.who, surfaces, where)
                added += 1
        return added, updated

    # --- users --------------------------------------------------------------------------

    def add_user(self, name: str, password: str, role: str) -> dict:
        from bridgetwin.defects.accounts import add_user

        with self.database.transaction() as session:
            user = add_user(session, name, password, role, self.who)
            return {"name": user.name, "role": user.role}

    # --- documents ----------------------------------------------------------------------

    def attach(self, guid: str, path: Path, document_type: str, title: str | None = None,
               document: str | None = None) -> dict:
        """Attach the file ``path`` to defect ``guid`` (or as a new version of ``document``)."""
        return self.attach_bytes(guid, Path(path).name, files.read_document(path), document_type, title, document)

    def attach_bytes(self, guid: str, filename: str, data: bytes, document_type: str, title: str | None = None,
                     document: str | None = None) -> dict:
        with self.database.transaction() as session:
            row = store.attach_document(session, self.documents, guid, filename, data, document_type, self.who, title, document)
            return store.document_dict(row.document)

    def docs(self, guid: str, where: DocumentFilter = DocumentFilter()) -> list[dict]:
        with self.database.transaction(write=False) as session:
            return [store.document_dict(d) for d in store.documents_of(session, guid, where)]


def _in_model(model, global_id: str) -> bool:
    try:
        model.by_guid(global_id)
        return True
    except RuntimeError:
        return False


def _matches(state: dict, where: DefectFilter) -> bool:
    """Whether an audit snapshot of a defect passes the filters."""
    checks = [
        (where.type, state["type"]), (where.severity, state["severity"]), (where.element, state["element"]),
        (where.status, state["status"]), (where.version, state["version"]),
    ]
    if any(wanted is not None and wanted != value for wanted, value in checks):
        return False
    created, modified = dt.datetime.fromisoformat(state["created"]), dt.datetime.fromisoformat(state["modified"])
    bounds = [
        (where.created_from, created, 1), (where.created_to, created, -1),
        (where.modified_from, modified, 1), (where.modified_to, modified, -1),
    ]
    return all(b is None or (v >= b if sign > 0 else v <= b) for b, v, sign in bounds)
