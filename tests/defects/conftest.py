"""The sample bridge model (a pier, a box girder, an abutment at Swiss LV95 coordinates), and
defect projects on SQLite and on a real PostgreSQL server started for the session."""

from __future__ import annotations

import pytest

from bridgetwin.defects.sample import write_sample_bridge


@pytest.fixture(scope="session")
def small_bridge(tmp_path_factory):
    """The sample bridge (pier, box girder, abutment) written once per session."""
    return write_sample_bridge(tmp_path_factory.mktemp("model") / "bridge.ifc")


@pytest.fixture(scope="session")
def postgres_server():
    from bridgetwin.defects.pgserver import find_binaries, start_server

    if find_binaries() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not installed; scripts/bootstrap installs postgresql")
    server = start_server()
    yield server
    server.stop()


_counter = iter(range(10**6))


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path) -> str | None:
    """None (the project's SQLite file) or the URL of a fresh PostgreSQL database."""
    if request.param == "sqlite":
        return None
    server = request.getfixturevalue("postgres_server")
    return server.create_database(f"defects_{next(_counter)}")


@pytest.fixture
def project(tmp_path, database_url, small_bridge):
    """A defect project in ``tmp_path`` on SQLite or PostgreSQL, with the small bridge's
    elements recorded."""
    from bridgetwin.defects import DefectProject

    with DefectProject(tmp_path / "project", database_url, "anna", create=True) as defects:
        defects.init(small_bridge.ifc)
        yield defects

