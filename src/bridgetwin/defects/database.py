"""Opening the inspection database: a SQLite file in the project folder by default, any
SQLAlchemy URL (``postgresql://…`` through psycopg 3) otherwise; schema by Alembic.

Every command runs in one transaction (:meth:`Database.transaction`): it commits only if
the whole command succeeded, so bad input leaves the database as it was.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import create_engine, event, inspect
from sqlalchemy.engine import Engine
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm.exc import StaleDataError
from sqlalchemy.orm import Session, sessionmaker

from bridgetwin.core.errors import DefectError, StaleVersionError

DEFAULT_FILE = "defects.sqlite"
MIGRATIONS = Path(__file__).parent / "migrations"


def database_url(project: Path, url: str | None) -> str:
    """The SQLAlchemy URL for ``url`` (``postgresql://`` is sent to psycopg 3) or, with no
    URL, the SQLite file ``project/defects.sqlite``."""
    if url is None:
        return f"sqlite:///{(Path(project) / DEFAULT_FILE).resolve()}"
    if url.startswith("postgresql://") or url.startswith("postgres://"):
        return "postgresql+psycopg://" + url.split("://", 1)[1]
    if url.startswith(("sqlite:", "postgresql+")):
        return url
    raise DefectError(f"--db: {url!r} is not a sqlite:/// or postgresql:// URL")


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    # WAL lets readers run beside one writer; the busy timeout makes concurrent uploaders
    # wait for the write lock instead of failing. The driver's own transaction handling
    # is switched off so that _sqlite_begin decides how a transaction starts.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA busy_timeout=30000")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


def _sqlite_begin(connection) -> None:
    # A write transaction takes the write lock at BEGIN: one that read first and then
    # wrote would fail at once (a stale WAL snapshot) when another writer committed
    # between, which the busy timeout does not cover.
    if connection.get_execution_options().get("write"):
        connection.exec_driver_sql("BEGIN IMMEDIATE")
    else:
        connection.exec_driver_sql("BEGIN")


@dataclass
class Database:
    """An engine and its session factory."""

    url: str
    engine: Engine
    sessions: sessionmaker
    writers: sessionmaker

    @contextlib.contextmanager
    def transaction(self, write: bool = True) -> Iterator[Session]:
        """One session in one transaction: committed on success, rolled back on any error.
        A stale version (optimistic locking) becomes :class:`DefectError`."""
        session = (self.writers if write else self.sessions)()
        try:
            with session.begin():
                yield session
        except StaleDataError as error:
            raise StaleVersionError(f"database: someone changed this record meanwhile ({error}); reload it and retry") from error
        except SQLAlchemyError as error:
            raise DefectError(f"database {self.safe_url}: {str(error).splitlines()[0]}") from error
        finally:
            session.close()

    @property
    def safe_url(self) -> str:
        """The URL with any password hidden, for messages."""
        return self.engine.url.render_as_string(hide_password=True)

    def is_current(self) -> bool:
        """True if the schema is at the newest migration."""
        from alembic.runtime.migration import MigrationContext
        from alembic.script import ScriptDirectory

        with self.engine.connect() as connection:
            current = MigrationContext.configure(connection).get_current_revision()
        return current == ScriptDirectory(str(MIGRATIONS)).get_current_head()

    def dispose(self) -> None:
        self.engine.dispose()


def open_database(project: Path, url: str | None = None, *, create: bool = False) -> Database:
    """Open the database of ``project`` (or at ``url``). ``create`` runs the migrations up
    to the newest schema; without it a database that is missing or not migrated is an
    error that says to run ``bridgetwin defects init``."""
    full = database_url(project, url)
    if full.startswith("sqlite:"):
        path = Path(full.split("///", 1)[1]) if "///" in full else None
        if path is not None and not create and not path.exists():
            raise DefectError(f"{path}: no defect database; run `bridgetwin defects init` first")
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(full, connect_args={"timeout": 30})
        event.listen(engine, "connect", _sqlite_pragmas)
        event.listen(engine, "begin", _sqlite_begin)
    else:
        engine = create_engine(full, pool_pre_ping=True, pool_size=10, max_overflow=10)
    database = Database(full, engine, sessionmaker(engine, expire_on_commit=False),
                        sessionmaker(engine.execution_options(write=True), expire_on_commit=False))
    try:
        if create:
            migrate(database)
        elif not inspect(engine).has_table("defects"):
            raise DefectError(f"{database.safe_url}: no defect tables; run `bridgetwin defects init` first")
    except SQLAlchemyError as error:
        raise DefectError(f"database {database.safe_url}: {str(error).splitlines()[0]}") from error
    return database


def migrate(database: Database, revision: str = "head") -> None:
    """Bring the schema to ``revision`` with the migrations shipped in the package."""
    from alembic import command
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    with database.engine.begin() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, revision)
