"""The segment output folder.

``OUT/labeled.laz`` (class, instance, class table), ``OUT/axis.csv`` (the axis used),
``OUT/sections/{view}_{k:04d}.png`` (section image) and ``..._mapping.png`` (matched
pixels in red), ``OUT/sections/index.json`` (pixel size and origin of every image),
``OUT/review.json`` (uncertain matches with a thumbnail each in ``OUT/thumbnails/`` and
the decision taken: null, "accept" or "reject") and ``OUT/matching.json`` (every match,
the sections, the instances, timings and the inputs, so a review can re-label).
Every file is written atomically.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from bridgetwin.core.errors import InputFileError
from bridgetwin.io.atomic import atomic_path
from bridgetwin.segment.match import Match
from bridgetwin.segment.run import SegmentationResult

THUMBNAIL_MARGIN = 10  # pixels of section around a match in its thumbnail
THUMBNAIL_ZOOM = 4


def _write_json(path: Path, data) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1))


def _write_png(path: Path, image: np.ndarray) -> None:
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), image):
            raise InputFileError(f"{path}: could not write the PNG image")


def thumbnail(result: SegmentationResult, match: Match) -> np.ndarray:
    """(h, w, 3) uint8 BGR: the match's neighbourhood, its element pixels in red."""
    image = result.slicings[match.view].stack[match.section]
    h, w = match.mask.shape
    r0, c0 = max(match.row - THUMBNAIL_MARGIN, 0), max(match.col - THUMBNAIL_MARGIN, 0)
    r1 = min(match.row + h + THUMBNAIL_MARGIN, image.shape[0])
    c1 = min(match.col + w + THUMBNAIL_MARGIN, image.shape[1])
    grey = np.where(image[r0:r1, c0:c1] > 0, 200, 30).astype(np.uint8)
    out = np.dstack([grey, grey, grey])
    rows, cols = np.nonzero(match.mask)
    rows, cols = rows + match.row - r0, cols + match.col - c0
    inside = (rows >= 0) & (rows < out.shape[0]) & (cols >= 0) & (cols < out.shape[1])
    out[rows[inside], cols[inside]] = (0, 0, 255)
    cv2.rectangle(out, (match.col - c0, match.row - r0), (match.col - c0 + w - 1, match.row - r0 + h - 1), (0, 200, 255), 1)
    if out.size == 0:
        out = np.zeros((1, 1, 3), np.uint8)
    return cv2.resize(out, None, fx=THUMBNAIL_ZOOM, fy=THUMBNAIL_ZOOM, interpolation=cv2.INTER_NEAREST)


def _match_record(result: SegmentationResult, match: Match, kept: bool) -> dict:
    image = result.slicings[match.view].images[match.section]
    return {
        "key": match.key,
        "view": match.view,
        "section": match.section,
        "station": image.station,
        "template": match.template,
        "class": match.class_name,
        "score": round(match.score, 4),
        "status": match.status,
        "kept": bool(kept),
        "bbox": [round(v, 3) for v in match.bbox(image)],
        "rotation_deg": match.rotation,
        "scale": match.scale,
    }


def write_outputs(
    result: SegmentationResult, out: str | Path, inputs: dict, decisions: dict[str, bool] | None = None
) -> Path:
    """Write the whole output folder; ``inputs`` (cloud, templates, axis paths, options)
    goes into matching.json. Returns ``out``."""
    from bridgetwin.io import write_cloud
    from bridgetwin.io.axis import write_axis_csv

    out = Path(out)
    (out / "sections").mkdir(parents=True, exist_ok=True)
    decisions = decisions or {}
    index = []
    for view, slicing in result.slicings.items():
        occupied = slicing.stack.reshape(len(slicing.stack), -1).any(axis=1)
        for k, image in enumerate(slicing.images):
            if not occupied[k]:
                continue
            stem = f"{view}_{k:04d}"
            _write_png(out / "sections" / f"{stem}.png", image.image)
            _write_png(out / "sections" / f"{stem}_mapping.png", result.mapping_image(view, k))
            index.append({
                "file": f"{stem}.png", "view": view, "section": k, "pixel_size": image.pixel_size,
                "t0": image.t0, "h0": image.h0, "station": image.station, "thickness": image.thickness,
            })
    _write_json(out / "sections" / "index.json", index)
    items = []
    for match in result.uncertain():
        name = f"thumbnails/{match.key.replace(':', '_')}.png"
        _write_png(out / name, thumbnail(result, match))
        record = _match_record(result, match, True)
        decision = decisions.get(match.key)
        record["thumbnail"] = name
        record["decision"] = None if decision is None else ("accept" if decision else "reject")
        items.append(record)
    _write_json(out / "review.json", {"items": items})
    cross = result.slicings.get("cross")
    matching = {
        "inputs": inputs,
        "operations": result.operations,
        "classes": sorted({t.class_name for t in result.templates}),
        "templates": [
            {"name": t.name, "class": t.class_name, "view": t.view, "expected_count": t.expected_count}
            for t in result.templates
        ],
        "cross_sections": None if cross is None else {
            "start": float(cross.centres[0] - cross.thickness / 2),
            "thickness": cross.thickness,
            "count": len(cross.centres),
        },
        "matches": [_match_record(result, m, k) for m, k in zip(result.matches, result.kept)],
        "instances": [
            {"class": i.class_name, "number": i.number, "side": i.side, "s_min": i.s_min,
             "s_max": i.s_max, "points": i.points}
            for i in result.instances
        ],
        "timings_s": {k: round(v, 3) for k, v in result.timings.items()},
    }
    _write_json(out / "matching.json", matching)
    write_axis_csv(result.alignment, out / "axis.csv")
    write_cloud(result.cloud, out / "labeled.laz")
    return out


def read_json(path: Path, what: str) -> dict:
    """Read a JSON file of the output folder; :class:`InputFileError` naming it if broken."""
    if not path.is_file():
        raise InputFileError(f"{path}: {what} not found; run `bridgetwin segment` into this folder first")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputFileError(f"{path}: broken {what} ({error}); re-run `bridgetwin segment`") from None


def read_decisions(out: str | Path) -> dict[str, bool]:
    """Decisions already taken in ``OUT/review.json``: match key -> accepted."""
    path = Path(out) / "review.json"
    if not path.is_file():
        return {}
    items = read_json(path, "review file").get("items", [])
    return {item["key"]: item["decision"] == "accept" for item in items if item.get("decision")}


def record_decision(out: str | Path, key: str, accept: bool) -> None:
    """Store one decision in ``OUT/review.json`` at once (atomically), so an interrupted
    review keeps every decision taken so far."""
    path = Path(out) / "review.json"
    review = read_json(path, "review file")
    for item in review.get("items", []):
        if item["key"] == key:
            item["decision"] = "accept" if accept else "reject"
    _write_json(path, review)
