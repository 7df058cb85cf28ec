"""Defect tracking: document retrieval, defects apply, concurrent uploads, viewer render.

Run on demand:
    .venv/bin/python bench/defects.py [--model out/bridge.ifc] [--defects 10000] [--documents 100000]
        [--apply-defects 1000] [--uploaders 8] [--uploads 1000] [--skip-viewer] [--work DIR]

- retrieval: p50/p95 of listing one defect's documents (with their versions) through the
  library, at 10 000 defects and 100 000 documents, on SQLite and on PostgreSQL (a server
  started here with fsync on). Aim: p95 < 20 ms.
- apply: `defects apply` of 1 000 defects (random points on the model's surfaces) to the
  model (default: the built-in sample bridge; pass --model for e.g. curved-350's IFC).
- uploads: 8 processes each uploading 1 000 / 8 documents at once, half of them new
  versions of 8 shared documents; checks none is lost or duplicated and version numbers
  are gapless, on both databases.
- viewer: time from navigation to the first frame with the model in headless Chromium.

Prints a table and writes bench/results/defects.json.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import random
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

RESULTS = Path(__file__).resolve().parent / "results"
PNG = b"\x89PNG\r\n\x1a\n"


def _percentiles(samples: list[float]) -> dict:
    ms = np.asarray(samples) * 1000.0
    return {"p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)),
            "max_ms": float(ms.max()), "n": len(samples)}


def make_project(folder: Path, url: str | None, model: Path):
    from bridgetwin.defects import DefectProject

    project = DefectProject(folder, url, who="bench", create=True)
    project.init(model)
    return project


def seed(project, defects: int, documents: int, rng: random.Random) -> None:
    """Insert ``defects`` defects and ``documents`` documents (one version each) in bulk;
    positions are not checked here (retrieval does not depend on them)."""
    from sqlalchemy import insert, select

    from bridgetwin.defects.schema import Defect, Document, DocumentVersion, Element, utcnow

    with project.database.transaction() as session:
        elements = list(session.scalars(select(Element.id)))
        now = utcnow()
        rows = [dict(guid=str(uuid.UUID(int=rng.getrandbits(128))), element_id=rng.choice(elements), type="crack",
                     severity="medium", grade=3, x=0.0, y=0.0, z=0.0, nx=0.0, ny=0.0, nz=1.0, radius=0.2, status="open",
                     notes="", created=now, modified=now, created_by="bench", version=1) for _ in range(defects)]
        for start in range(0, len(rows), 5000):
            session.execute(insert(Defect), rows[start:start + 5000])
        ids = list(session.scalars(select(Defect.id).order_by(Defect.id)))
        kinds = ("photo", "report", "drawing", "measurement")
        docs = [dict(guid=str(uuid.UUID(int=rng.getrandbits(128))), defect_id=ids[i % len(ids)], type=kinds[i % 4],
                     title=f"document {i}", created=now, modified=now, version=1) for i in range(documents)]
        for start in range(0, len(docs), 5000):
            session.execute(insert(Document), docs[start:start + 5000])
        doc_ids = list(session.scalars(select(Document.id).order_by(Document.id)))
        versions = [dict(document_id=d, version=1, sha256=f"{d:064x}", filename=f"{d}.png", size=1000,
                         media_type="image/png", created=now, author="bench") for d in doc_ids]
        for start in range(0, len(versions), 5000):
            session.execute(insert(DocumentVersion), versions[start:start + 5000])


def bench_retrieval(project, samples: int, rng: random.Random) -> dict:
    from sqlalchemy import select

    from bridgetwin.defects.schema import Defect

    with project.database.transaction(write=False) as session:
        guids = list(session.scalars(select(Defect.guid)))
    for guid in rng.sample(guids, 20):  # warm the pool and the caches
        project.docs(guid)
    times = []
    counts = []
    for guid in rng.sample(guids, samples):
        start = time.perf_counter()
        documents = project.docs(guid)
        times.append(time.perf_counter() - start)
        counts.append(len(documents))
    return {**_percentiles(times), "documents_per_defect": float(np.mean(counts))}


def bench_apply(folder: Path, model: Path, count: int, rng_seed: int) -> dict:
    """Import ``count`` defects at random surface points, then time `defects apply`."""
    import trimesh

    from bridgetwin.defects.files import element_meshes, open_ifc

    project = make_project(folder, None, model)
    meshes = element_meshes(open_ifc(model))
    rng = np.random.default_rng(rng_seed)
    guids = sorted(meshes)
    areas = np.array([trimesh.Trimesh(*meshes[g], process=False).area for g in guids])
    picks = rng.choice(len(guids), size=count, p=areas / areas.sum())
    kinds = ["crack", "spalling", "efflorescence", "rust_stain", "leakage"]
    rows = []
    for n, index in enumerate(picks):
        vertices, faces = meshes[guids[index]]
        centre = vertices.mean(axis=0)
        tm = trimesh.Trimesh(vertices - centre, faces, process=False)
        point = trimesh.sample.sample_surface(tm, 1, seed=int(rng.integers(1 << 31)))[0][0] + centre
        rows.append({"element": guids[index], "type": kinds[n % len(kinds)], "x": point[0], "y": point[1],
                     "z": point[2], "radius": float(rng.uniform(0.1, 0.5)), "grade": int(rng.integers(1, 6))})
    source = folder / "defects.json"
    source.write_text(json.dumps(rows))
    start = time.perf_counter()
    project.import_file(source)
    import_s = time.perf_counter() - start
    start = time.perf_counter()
    result = project.apply(model, folder / "inspected.ifc")
    first_s = time.perf_counter() - start
    start = time.perf_counter()
    again = project.apply(folder / "inspected.ifc", folder / "inspected-2.ifc")
    again_s = time.perf_counter() - start
    project.close()
    return {"defects": count, "import_s": import_s, "apply_s": first_s, "reapply_s": again_s,
            "created": result.created, "updated_on_reapply": again.updated, "created_on_reapply": again.created,
            "model": str(model), "elements": len(guids)}


def _uploader(args) -> list[str]:
    folder, url, worker, uploads, shared = args
    from bridgetwin.defects import DefectProject

    project = DefectProject(Path(folder), url, who=f"uploader{worker}")
    project.docs(shared["defect"])  # connect before the clock starts
    start = time.perf_counter()
    made = []
    for n in range(uploads):
        data = PNG + f"uploader {worker} document {n}".encode()
        if n % 2 == 0:
            doc = project.attach_bytes(shared["defect"], f"w{worker}-{n}.png", data, "photo")
        else:
            doc = project.attach_bytes(shared["defect"], f"w{worker}-{n}.png", data, "photo",
                                       document=shared["documents"][(worker + n) % len(shared["documents"])])
        made.append(doc["guid"])
    seconds = time.perf_counter() - start
    project.close()
    return seconds


def bench_uploads(folder: Path, url: str | None, model: Path, uploaders: int, uploads: int, sample) -> dict:
    from sqlalchemy import func, select

    from bridgetwin.defects import DefectInput
    from bridgetwin.defects.schema import Document, DocumentVersion

    project = make_project(folder, url, model)
    defect = project.add(DefectInput(element=sample.guids["pier"], type="crack", position=sample.on_pier(0.0),
                                     radius=0.3, grade=3))
    shared = [project.attach_bytes(defect["guid"], f"shared{i}.png", PNG + f"shared {i}".encode(), "photo")["guid"]
              for i in range(uploaders)]
    with project.database.transaction(write=False) as session:
        versions_before = session.scalar(select(func.count()).select_from(DocumentVersion))
    per = uploads // uploaders
    jobs = [(str(folder), url, w, per, {"defect": defect["guid"], "documents": shared}) for w in range(uploaders)]
    with multiprocessing.get_context("spawn").Pool(uploaders) as pool:
        seconds = max(pool.map(_uploader, jobs))  # the slowest uploader's own upload time
    with project.database.transaction(write=False) as session:
        versions = session.scalar(select(func.count()).select_from(DocumentVersion)) - versions_before
        shas = session.scalar(select(func.count(func.distinct(DocumentVersion.sha256))))
        gapless = True
        for document in session.scalars(select(Document)):
            numbers = sorted(session.scalars(select(DocumentVersion.version).where(DocumentVersion.document_id == document.id)))
            gapless &= numbers == list(range(1, document.version + 1))
    files = sum(1 for p in (folder / "documents").rglob("*") if p.is_file() and not p.name.startswith("."))
    project.close()
    expected = per * uploaders
    return {"uploads": expected, "written": versions, "lost": expected - versions if versions < expected else 0,
            "duplicated": versions - expected if versions > expected else 0, "distinct_files": files,
            "distinct_hashes": shas, "versions_gapless": gapless, "seconds": seconds,
            "uploads_per_s": expected / seconds}


def bench_viewer(folder: Path, model: Path, runs: int = 3) -> dict:
    from playwright.sync_api import sync_playwright

    from bridgetwin.web.app import CHROMIUM_FLAGS, serving_in_thread

    project = make_project(folder, None, model)
    project.add_user("bench", "bench-password", "planner")
    project.close()
    firsts, loads = [], []
    with serving_in_thread(folder) as url, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_FLAGS, headless=True)
        for _ in range(runs):
            context = browser.new_context(viewport={"width": 1280, "height": 800})
            page = context.new_page()
            page.request.post(f"{url}/api/login", data={"name": "bench", "password": "bench-password"})
            page.goto(f"{url}/static/index.html")
            page.wait_for_function("window.bridgetwin && window.bridgetwin.firstRenderMs !== null", timeout=600_000)
            firsts.append(page.evaluate("() => window.bridgetwin.firstRenderMs") / 1000.0)
            loads.append(page.evaluate("() => window.bridgetwin.modelLoadedMs") / 1000.0)
            context.close()
        browser.close()
    return {"first_render_s": statistics.median(firsts), "model_loaded_s": statistics.median(loads),
            "runs": runs, "model": str(model), "model_mb": model.stat().st_size / 1e6}


def preset_model(preset: str, folder: Path) -> Path:
    """The IFC model of a synthetic preset's true element geometry (no scan, no
    segmentation: the same elements and triangle counts the pipeline aims at)."""
    from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc
    from bridgetwin.synth.run import synthesize

    path = folder / f"{preset}.ifc"
    if path.is_file():
        return path
    made = synthesize(preset, scan=False)
    ontology = load_ontology()
    # Terrain and other context are not elements of the model.
    meshes = [mesh for mesh in made.bridge.elements if ontology.has_element(mesh.class_name)]
    folder.mkdir(parents=True, exist_ok=True)
    return write_ifc(build_model(meshes, ontology, ModelSettings(project_name=preset, epsg=2056)), path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=None, help="IFC model for apply and the viewer")
    parser.add_argument("--preset", default="curved-350",
                        help="without --model: build this synthetic preset's true geometry to IFC ('' = the sample bridge)")
    parser.add_argument("--defects", type=int, default=10_000)
    parser.add_argument("--documents", type=int, default=100_000)
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--apply-defects", type=int, default=1000)
    parser.add_argument("--uploaders", type=int, default=8)
    parser.add_argument("--uploads", type=int, default=1000)
    parser.add_argument("--skip-viewer", action="store_true")
    parser.add_argument("--parts", default="retrieval,uploads,apply,viewer",
                        help="comma-separated parts to run (retrieval, uploads, apply, viewer)")
    parser.add_argument("--skip-postgres", action="store_true")
    parser.add_argument("--work", type=Path, default=None)
    args = parser.parse_args()

    from bridgetwin.defects.pgserver import find_binaries, start_server
    from bridgetwin.defects.sample import write_sample_bridge

    work = args.work or Path(tempfile.mkdtemp(prefix="bench-defects-"))
    work.mkdir(parents=True, exist_ok=True)
    sample = write_sample_bridge(work / "sample.ifc")
    model = args.model or (preset_model(args.preset, work) if args.preset else sample.ifc)
    results: dict = {"model": str(model), "defects": args.defects, "documents": args.documents}
    server = None
    backends = [("sqlite", None)]
    if not args.skip_postgres and find_binaries() is not None:
        server = start_server(durable=True)
        backends.append(("postgresql", None))
    parts = set(args.parts.split(","))
    if args.skip_viewer:
        parts.discard("viewer")
    try:
        for name, _ in backends:
            if "retrieval" in parts:
                url = server.create_database(f"bench_{name}") if name == "postgresql" else None
                folder = work / f"retrieval-{name}"
                project = make_project(folder, url, sample.ifc)
                start = time.perf_counter()
                seed(project, args.defects, args.documents, random.Random(1))
                seed_s = time.perf_counter() - start
                results[f"retrieval_{name}"] = {**bench_retrieval(project, args.samples, random.Random(2)),
                                                "seed_s": seed_s}
                project.close()
            if "uploads" in parts:
                url = server.create_database(f"uploads_{name}") if name == "postgresql" else None
                results[f"uploads_{name}"] = bench_uploads(work / f"uploads-{name}", url, sample.ifc, args.uploaders,
                                                          args.uploads, sample)
        if "apply" in parts:
            results["apply"] = bench_apply(work / "apply", model, args.apply_defects, 3)
        if "viewer" in parts:
            results["viewer"] = bench_viewer(work / "viewer", model)
    finally:
        if server is not None:
            server.stop()

    table = Table(title=f"defects: {args.defects} defects, {args.documents} documents")
    table.add_column("measure")
    table.add_column("value")
    for name, _ in backends:
        if f"retrieval_{name}" in results:
            r = results[f"retrieval_{name}"]
            table.add_row(f"documents of one defect, {name}", f"p50 {r['p50_ms']:.2f} ms, p95 {r['p95_ms']:.2f} ms "
                          f"({r['documents_per_defect']:.0f} docs each, {r['n']} samples)")
        if f"uploads_{name}" in results:
            u = results[f"uploads_{name}"]
            table.add_row(f"{args.uploaders} uploaders, {name}", f"{u['written']}/{u['uploads']} written, lost {u['lost']}, "
                          f"duplicated {u['duplicated']}, versions gapless {u['versions_gapless']}, "
                          f"{u['uploads_per_s']:.0f}/s")
    if "apply" in results:
        a = results["apply"]
        table.add_row(f"apply {a['defects']} defects", f"{a['apply_s']:.1f} s (again in place: {a['reapply_s']:.1f} s, "
                      f"{a['created_on_reapply']} created); import {a['import_s']:.1f} s")
    if "viewer" in results:
        v = results["viewer"]
        table.add_row("viewer first render", f"{v['first_render_s']:.2f} s (model {v['model_mb']:.1f} MB)")
    Console(width=160).print(table)
    RESULTS.mkdir(parents=True, exist_ok=True)
    name = "defects.json" if parts >= {"retrieval", "uploads", "apply", "viewer"} else f"defects-{'-'.join(sorted(parts))}.json"
    (RESULTS / name).write_text(json.dumps(results, indent=2))
    print(f"wrote {RESULTS / name}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    main()
