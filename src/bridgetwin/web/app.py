"""The web app of a defect project (``bridgetwin serve PROJECT``).

Pages and libraries are served from this package (``static/``) and from the npm packages
``scripts/bootstrap`` installs in ``vendor/node_modules``: nothing loads from the internet.
The JSON API under ``/api`` reads and writes the inspection database, one transaction per
request. Sessions are random tokens in an HttpOnly cookie (or an ``Authorization: Bearer``
header), kept in memory; roles: inspectors write, planners read, managers manage users and
the schema. Uploaded documents go to the project's content-addressed store, never to a
served folder and never under a name the user gave.
"""


import contextlib
import datetime as dt
import secrets
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from bridgetwin.core.errors import BridgetwinError, DefectError, StaleVersionError
from bridgetwin.defects.dates import parse_when

HERE = Path(__file__).parent
STATIC = HERE / "static"
VENDOR = HERE / "vendor" / "node_modules"
#: Served folders of the npm packages: (URL prefix, folder inside node_modules).
VENDOR_FOLDERS = (("/vendor/three/build", "three/build"), ("/vendor/three/addons", "three/examples/jsm"),
                  ("/vendor/web-ifc", "web-ifc"))
SESSION_COOKIE = "bridgetwin_session"
#: A session ends after this many seconds without a request.
SESSION_IDLE = 8 * 3600
WRITE_ROLES = ("inspector",)
READ_ROLES = ("inspector", "planner", "manager")


@dataclass
class Session:
    user: str
    role: str
    seen: float


class Sessions:
    """Random tokens -> sessions, in memory, thread-safe."""

    def __init__(self):
        self._lock = threading.Lock()
        self._by_token: dict[str, Session] = {}

    def open(self, user: str, role: str) -> str:
        token = secrets.token_urlsafe(32)
        with self._lock:
            self._by_token[token] = Session(user, role, time.monotonic())
        return token

    def get(self, token: str | None) -> Session | None:
        if not token:
            return None
        with self._lock:
            session = self._by_token.get(token)
            if session is None:
                return None
            if time.monotonic() - session.seen > SESSION_IDLE:
                del self._by_token[token]
                return None
            session.seen = time.monotonic()
            return session

    def close(self, token: str | None) -> None:
        with self._lock:
            self._by_token.pop(token or "", None)


def _date(text: str | None, end: bool = False) -> dt.datetime | None:
    return parse_when(text, end, DefectError)


def create_app(project_folder: Path, url: str | None = None):
    """The FastAPI app of the project in ``project_folder`` (database at ``url``, default
    its SQLite file)."""
    from fastapi import Depends, FastAPI, File, Form, HTTPException, Request, Response, UploadFile
    from fastapi.responses import FileResponse, JSONResponse, RedirectResponse
    from fastapi.staticfiles import StaticFiles
    from pydantic import BaseModel

    from bridgetwin.defects import DefectFilter, DefectInput, DefectProject, DocumentFilter, store
    from bridgetwin.defects.accounts import check_password, list_users
    from bridgetwin.defects.catalogue import load_catalogue, severity_table
    from bridgetwin.defects.database import migrate
    from bridgetwin.defects.files import local_to_project, open_ifc

    project = DefectProject(project_folder, url, who="web")
    sessions = Sessions()
    model_path = project.ifc_path()
    model = open_ifc(model_path)
    frame = local_to_project(model)
    surfaces_lock = threading.Lock()
    app = FastAPI(title="bridgetwin", docs_url=None, redoc_url=None, openapi_url=None)
    app.state.project = project

    @app.middleware("http")
    async def _refuse_oversized(request: Request, call_next):
        # Refused before the multipart body is read and spooled to disk.
        length = request.headers.get("content-length", "")
        if request.method == "POST" and length.isdigit() and int(length) > store.MAX_DOCUMENT_BYTES + 1024 * 1024:
            return JSONResponse({"detail": f"upload: {length} bytes is more than the {store.MAX_DOCUMENT_BYTES} "
                                           "a document may have"}, status_code=413)
        return await call_next(request)

    @app.exception_handler(BridgetwinError)
    async def _bridgetwin_error(_request, error: BridgetwinError):
        status = 409 if isinstance(error, StaleVersionError) else 400
        return JSONResponse({"detail": str(error)}, status_code=status)

    # --- sessions -------------------------------------------------------------------------

    def _token(request: Request) -> str | None:
        header = request.headers.get("authorization", "")
        if header.lower().startswith("bearer "):
            return header[7:].strip()
        return request.cookies.get(SESSION_COOKIE)

    def reader(request: Request) -> Session:
        session = sessions.get(_token(request))
        if session is None or session.role not in READ_ROLES:
            raise HTTPException(401, "log in first")
        return session

    def writer(session: Session = Depends(reader)) -> Session:
        if session.role not in WRITE_ROLES:
            raise HTTPException(403, f"{session.user} is a {session.role}: only inspectors create and edit defects")
        return session

    def manager(session: Session = Depends(reader)) -> Session:
        if session.role != "manager":
            raise HTTPException(403, f"{session.user} is a {session.role}: only the database manager does this")
        return session

    def as_user(session: Session):
        """The project recording changes as the session's user."""
        return project.acting_as(session.user)

    class Login(BaseModel):
        name: str
        password: str

    @app.post("/api/login")
    def login(body: Login, response: Response):
        with project.database.transaction(write=False) as db:
            try:
                user = check_password(db, body.name, body.password)
            except DefectError as error:
                raise HTTPException(401, str(error)) from None
            name, role = user.name, user.role
        token = sessions.open(name, role)
        response.set_cookie(SESSION_COOKIE, token, httponly=True, samesite="strict", max_age=SESSION_IDLE)
        return {"name": name, "role": role, "token": token}

    @app.post("/api/logout")
    def logout(request: Request, response: Response):
        sessions.close(_token(request))
        response.delete_cookie(SESSION_COOKIE)
        return {"ok": True}

    @app.get("/api/me")
    def me(session: Session = Depends(reader)):
        return {"name": session.user, "role": session.role}

    # --- model ----------------------------------------------------------------------------

    @app.get("/api/model")
    def model_file(_session: Session = Depends(reader)):
        return FileResponse(model_path, media_type="application/x-step", filename=model_path.name)

    @app.get("/api/frame")
    def model_frame(_session: Session = Depends(reader)):
        """The 4x4 matrix (row-major) from the model's local coordinates to the project CRS."""
        with project.database.transaction(write=False) as db:
            bridge = store.the_bridge(db).name
        return {"local_to_project": frame.tolist(), "bridge": bridge}

    @app.get("/api/catalogue")
    def catalogue(_session: Session = Depends(reader)):
        return {"types": [{"key": t.key, "label": t.label, "loses_material": t.loses_material, "crack": t.crack}
                          for t in load_catalogue().values()],
                "severities": severity_table()}

    @app.get("/api/elements/{global_id}")
    def element(global_id: str, _session: Session = Depends(reader)):
        import ifcopenshell.util.element

        with project.database.transaction(write=False) as db:
            row = store.element_by_guid(db, global_id)
            info = {"guid": row.global_id, "class": row.ifc_class, "name": row.name}
        try:
            entity = model.by_guid(global_id)
        except RuntimeError:
            entity = None
        properties = {}
        if entity is not None:
            for name, values in ifcopenshell.util.element.get_psets(entity).items():
                properties[name] = {k: v for k, v in values.items() if k != "id"}
        info["properties"] = properties
        info["defects"] = project.list(DefectFilter(element=global_id))
        return info

    # --- defects --------------------------------------------------------------------------

    @app.get("/api/defects")
    def defects(type: str | None = None, severity: str | None = None, element: str | None = None,
                status: str | None = None, created_from: str | None = None, created_to: str | None = None,
                modified_from: str | None = None, modified_to: str | None = None, version: int | None = None,
                _session: Session = Depends(reader)):
        where = DefectFilter(type or None, severity or None, element or None, status or None, _date(created_from),
                             _date(created_to, True), _date(modified_from), _date(modified_to, True), version)
        return project.list(where)

    class NewDefect(BaseModel):
        element: str
        type: str
        position: tuple[float, float, float]
        radius: float
        normal: tuple[float, float, float] | None = None
        severity: str | None = None
        grade: int | None = None
        crack_width: float | None = None
        crack_length: float | None = None
        notes: str = ""

    @app.post("/api/defects", status_code=201)
    def add_defect(body: NewDefect, session: Session = Depends(writer)):
        with surfaces_lock:
            project.load_surfaces()
        item = DefectInput(element=body.element, type=body.type, position=body.position, radius=body.radius,
                           normal=body.normal, severity=body.severity, grade=body.grade, crack_width=body.crack_width,
                           crack_length=body.crack_length, notes=body.notes)
        return as_user(session).add(item)

    class Edit(BaseModel):
        version: int
        changes: dict

    @app.patch("/api/defects/{guid}")
    def edit_defect(guid: str, body: Edit, session: Session = Depends(writer)):
        return as_user(session).edit(guid, body.version, body.changes)

    @app.get("/api/defects/{guid}/documents")
    def documents(guid: str, type: str | None = None, created_from: str | None = None, created_to: str | None = None,
                  modified_from: str | None = None, modified_to: str | None = None, version: int | None = None,
                  _session: Session = Depends(reader)):
        where = DocumentFilter(type or None, _date(created_from), _date(created_to, True), _date(modified_from),
                               _date(modified_to, True), version)
        return project.docs(guid, where)

    @app.post("/api/defects/{guid}/documents", status_code=201)
    async def upload(guid: str, file: UploadFile = File(...), type: str = Form(...),
                     title: str | None = Form(None), document: str | None = Form(None),
                     session: Session = Depends(writer)):
        limit = store.MAX_DOCUMENT_BYTES
        data = await file.read(limit + 1)
        if len(data) > limit:
            raise DefectError(f"{file.filename}: more than the {limit} bytes a document may have")
        return as_user(session).attach_bytes(guid, file.filename or "upload", data, type, title or None, document or None)

    @app.get("/api/documents/{document_guid}/file")
    def document_file(document_guid: str, version: int | None = None, download: bool = False,
                      _session: Session = Depends(reader)):
        with project.database.transaction(write=False) as db:
            row = store.document_version(db, document_guid, version)
            sha, media, filename = row.sha256, row.media_type, row.filename
        path = project.documents.path_of(sha)
        if not path.is_file():
            raise HTTPException(404, f"document {document_guid}: file missing from the store")
        disposition = "attachment" if download else "inline"
        return FileResponse(path, media_type=media, filename=filename, content_disposition_type=disposition,
                            headers={"X-Content-Type-Options": "nosniff", "Content-Security-Policy": "sandbox"})

    # --- manager --------------------------------------------------------------------------

    class NewUser(BaseModel):
        name: str
        password: str
        role: str

    @app.get("/api/users")
    def users(_session: Session = Depends(manager)):
        with project.database.transaction(write=False) as db:
            return list_users(db)

    @app.post("/api/users", status_code=201)
    def add_user(body: NewUser, session: Session = Depends(manager)):
        return as_user(session).add_user(body.name, body.password, body.role)

    @app.get("/api/schema")
    def schema(_session: Session = Depends(manager)):
        return {"current": project.database.is_current()}

    @app.post("/api/schema/upgrade")
    def upgrade(_session: Session = Depends(manager)):
        migrate(project.database)
        return {"current": project.database.is_current()}

    # --- pages and libraries --------------------------------------------------------------

    @app.get("/")
    def index():
        return RedirectResponse("/static/index.html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    for prefix, folder in VENDOR_FOLDERS:
        if (VENDOR / folder).is_dir():
            app.mount(prefix, StaticFiles(directory=VENDOR / folder), name=prefix)
    return app


def vendor_missing() -> list[str]:
    """npm folders the viewer needs that are not installed (scripts/bootstrap installs them)."""
    return [folder for _, folder in VENDOR_FOLDERS if not (VENDOR / folder).is_dir()]


def serve(project_folder: Path, url: str | None, host: str, port: int) -> None:
    """Run the app with uvicorn until interrupted."""
    import uvicorn

    missing = vendor_missing()
    if missing:
        raise DefectError(f"web: the viewer's libraries are missing ({', '.join(missing)}); run scripts/bootstrap "
                          f"(npm ci in {VENDOR.parent})")
    uvicorn.run(create_app(project_folder, url), host=host, port=port, log_level="warning")


#: Debian's headless Chromium as tests and benchmarks drive it: as root it needs
#: --no-sandbox, and with no internet its background connections only fail
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


@contextlib.contextmanager
def serving_in_thread(project_folder: Path):
    """The app run by uvicorn on a free loopback port in a background thread, until the
    block ends; yields its base URL (tests and benchmarks drive it with a browser)."""
    import socket

    import uvicorn

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(project_folder), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join()
