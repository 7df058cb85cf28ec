"""The inspection database as SQLAlchemy 2 tables.

Times are UTC without a zone (SQLite keeps no zone; both back ends then compare alike).
Positions and normals are in the project CRS of the IFC model, metres. The migrations in
``migrations/versions`` create exactly these tables; a change here needs a new revision.
"""

from __future__ import annotations

import datetime as dt

from sqlalchemy import JSON, CheckConstraint, DateTime, Float, ForeignKey, Index, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

SEVERITIES = ("low", "medium", "high")
STATUSES = ("open", "monitored", "repaired")
DOCUMENT_TYPES = ("photo", "report", "drawing", "measurement")
INSPECTION_KINDS = ("routine", "principal", "special")
ROLES = ("inspector", "planner", "manager")


def utcnow() -> dt.datetime:
    """Now in UTC, without a zone (how every time is stored)."""
    return dt.datetime.now(dt.UTC).replace(tzinfo=None)


class Base(DeclarativeBase):
    pass


class Bridge(Base):
    __tablename__ = "bridges"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    ifc_path: Mapped[str | None] = mapped_column(String(1000))
    created: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    elements: Mapped[list[Element]] = relationship(back_populates="bridge")


class Element(Base):
    __tablename__ = "elements"
    id: Mapped[int] = mapped_column(primary_key=True)
    bridge_id: Mapped[int] = mapped_column(ForeignKey("bridges.id"))
    global_id: Mapped[str] = mapped_column(String(22), unique=True)
    ifc_class: Mapped[str] = mapped_column(String(100))
    name: Mapped[str | None] = mapped_column(String(200))
    bridge: Mapped[Bridge] = relationship(back_populates="elements")


class Inspection(Base):
    __tablename__ = "inspections"
    id: Mapped[int] = mapped_column(primary_key=True)
    bridge_id: Mapped[int] = mapped_column(ForeignKey("bridges.id"))
    date: Mapped[dt.date] = mapped_column()
    inspector: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(20))
    __table_args__ = (CheckConstraint("kind in ('routine', 'principal', 'special')", name="inspection_kind"),)


class Defect(Base):
    __tablename__ = "defects"
    id: Mapped[int] = mapped_column(primary_key=True)
    guid: Mapped[str] = mapped_column(String(36), unique=True)
    element_id: Mapped[int] = mapped_column(ForeignKey("elements.id"), index=True)
    inspection_id: Mapped[int | None] = mapped_column(ForeignKey("inspections.id"))
    type: Mapped[str] = mapped_column(String(50), index=True)
    severity: Mapped[str] = mapped_column(String(10))
    grade: Mapped[int] = mapped_column(Integer)
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)
    z: Mapped[float] = mapped_column(Float)
    nx: Mapped[float] = mapped_column(Float)
    ny: Mapped[float] = mapped_column(Float)
    nz: Mapped[float] = mapped_column(Float)
    radius: Mapped[float] = mapped_column(Float)
    crack_width: Mapped[float | None] = mapped_column(Float)
    crack_length: Mapped[float | None] = mapped_column(Float)
    status: Mapped[str] = mapped_column(String(20), default="open")
    notes: Mapped[str] = mapped_column(Text, default="")
    created: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    modified: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    created_by: Mapped[str] = mapped_column(String(200))
    version: Mapped[int] = mapped_column(Integer, nullable=False)
    element: Mapped[Element] = relationship()
    documents: Mapped[list[Document]] = relationship(back_populates="defect", order_by="Document.id")
    __mapper_args__ = {"version_id_col": version}
    __table_args__ = (
        CheckConstraint("severity in ('low', 'medium', 'high')", name="defect_severity"),
        CheckConstraint("grade between 1 and 5", name="defect_grade"),
        CheckConstraint("status in ('open', 'monitored', 'repaired')", name="defect_status"),
        CheckConstraint("radius > 0", name="defect_radius"),
    )


class Document(Base):
    __tablename__ = "documents"
    id: Mapped[int] = mapped_column(primary_key=True)
    guid: Mapped[str] = mapped_column(String(36), unique=True)
    defect_id: Mapped[int] = mapped_column(ForeignKey("defects.id"))
    type: Mapped[str] = mapped_column(String(20))
    title: Mapped[str] = mapped_column(String(300))
    created: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    modified: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    version: Mapped[int] = mapped_column(Integer, default=1)
    defect: Mapped[Defect] = relationship(back_populates="documents")
    versions: Mapped[list[DocumentVersion]] = relationship(back_populates="document", order_by="DocumentVersion.version")
    __table_args__ = (
        CheckConstraint("type in ('photo', 'report', 'drawing', 'measurement')", name="document_type"),
        Index("ix_documents_defect", "defect_id", "type"),
    )


class DocumentVersion(Base):
    __tablename__ = "document_versions"
    id: Mapped[int] = mapped_column(primary_key=True)
    document_id: Mapped[int] = mapped_column(ForeignKey("documents.id"), index=True)
    version: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    filename: Mapped[str] = mapped_column(String(300))
    size: Mapped[int] = mapped_column(Integer)
    media_type: Mapped[str] = mapped_column(String(100))
    created: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow)
    author: Mapped[str] = mapped_column(String(200))
    document: Mapped[Document] = relationship(back_populates="versions")
    __table_args__ = (UniqueConstraint("document_id", "version", name="document_version_unique"),)


class User(Base):
    __tablename__ = "users"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    password_hash: Mapped[str] = mapped_column(String(200))
    role: Mapped[str] = mapped_column(String(20))
    __table_args__ = (CheckConstraint("role in ('inspector', 'planner', 'manager')", name="user_role"),)


class Audit(Base):
    """One row per change: who, when, what (the entity's whole state after the change, or
    None when it was deleted), so any entity's state at a date can be read back."""

    __tablename__ = "audit"
    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[dt.datetime] = mapped_column(DateTime, default=utcnow, index=True)
    who: Mapped[str] = mapped_column(String(200))
    entity: Mapped[str] = mapped_column(String(50))
    guid: Mapped[str] = mapped_column(String(36))
    action: Mapped[str] = mapped_column(String(20))
    data: Mapped[dict | None] = mapped_column(JSON)
    __table_args__ = (Index("ix_audit_entity_guid", "entity", "guid", "at"),)
