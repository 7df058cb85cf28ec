"""The segment output folder.

``OUT/labeled.laz`` (class, instance, class table), ``OUT/axis.csv`` (the axis used),
``OUT/sections/{view}_{k:04d}.png`` (section image) and ``..._mapping.png`` (matched
pixels in red), ``OUT/sections/index.json`` (pixel size and origin of every image),
``OUT/review.json`` (uncertain matches with a thumbnail each in ``OUT/thumbnails/`` and
the decision taken: null, "accept" or "reject") and ``OUT/matching.json`` (every match,
the sections, the instances, timings and the inputs, so a review can re-label) and
``OUT/instances.json`` (per instance its class, number, station range, and the template
that made it, with its anchor and score: what mesh reads to choose each profile).
Every file is written atomically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from bridgetwin.core.errors import InputFileError
from bridgetwin.core.schema import check_object, check_records, read_json_file
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.lock import output_lock
from bridgetwin.segment.instances import instance_sources

if TYPE_CHECKING:  # annotations only: reading a segment folder needs no matching code
    from bridgetwin.segment.match import Match
    from bridgetwin.segment.objects import SegmentationResult

THUMBNAIL_MARGIN = 10  # pixels of section around a match in its thumbnail
THUMBNAIL_ZOOM = 4
INSTANCES = "instances.json"


@dataclass(frozen=True)
class SegmentOutput:
    """The segment stage's output folder: the one place that knows its file names.

    Other stages and the report ask it for a path or a checked record, never join a file
    name to the folder themselves.

    >>> out = SegmentOutput("out/segment")
    >>> out.labeled.as_posix(), out.matching.name, out.section_image("cross_0012", mapping=True).as_posix()
    ('out/segment/labeled.laz', 'matching.json', 'out/segment/sections/cross_0012_mapping.png')
    >>> [path.name for path in out.files()]
    ['labeled.laz', 'matching.json', 'instances.json']
    """

    folder: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def labeled(self) -> Path:
        """The labeled cloud (class, instance, class table)."""
        return self.folder / "labeled.laz"

    @property
    def axis(self) -> Path:
        """The axis the segmentation used (CSV, x,y,z per vertex)."""
        return self.folder / "axis.csv"

    @property
    def matching(self) -> Path:
        """The matching table: inputs, every match, the cross-sections, instances, timings."""
        return self.folder / "matching.json"

    @property
    def instances(self) -> Path:
        """Per instance its class, number, station range and the template that made it."""
        return self.folder / INSTANCES

    @property
    def review(self) -> Path:
        """The queue of uncertain matches and the decisions taken."""
        return self.folder / "review.json"

    @property
    def sections(self) -> Path:
        """The folder of section images, their mapping images and ``index.json``."""
        return self.folder / "sections"

    @property
    def section_index(self) -> Path:
        """Pixel size, origin and station of every section image."""
        return self.sections / SECTION_INDEX

    @property
    def thumbnails(self) -> Path:
        """The folder of the uncertain matches' thumbnails."""
        return self.folder / "thumbnails"

    def section_image(self, stem: str, mapping: bool = False) -> Path:
        """The image of section ``stem`` (``{view}_{k:04d}``, or an index record's ``file``),
        or its mapping image (matched pixels in red)."""
        stem = Path(stem).stem
        return self.sections / (f"{stem}_mapping.png" if mapping else f"{stem}.png")

    def files(self) -> list[Path]:
        """What a finished run always leaves: labeled cloud, matching table, instances."""
        return [self.labeled, self.matching, self.instances]

    def read_matching(self) -> dict:
        """The matching table, checked to be a JSON object."""
        return read_json(self.matching, "matching table")

    def read_instances(self) -> list[dict]:
        """The checked records of ``instances.json`` (see :func:`read_instances`)."""
        return read_instances(self.instances)

    def read_sections(self) -> list[dict]:
        """The checked section image index (see :func:`read_section_index`)."""
        return read_section_index(self.sections)

    def read_review(self) -> dict:
        """The checked review queue (see :func:`read_review`)."""
        return read_review(self.folder)

    def read_decisions(self) -> dict[str, bool]:
        """Match key -> accepted, for the decisions already taken."""
        return read_decisions(self.folder)

    def read_axis(self):
        """The axis the segmentation used, an :class:`~bridgetwin.core.types.Alignment`."""
        from bridgetwin.io.axis import read_axis_csv

        return read_axis_csv(self.axis)


def _write_json(path: Path, data) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1))


def _write_png(path: Path, image: np.ndarray) -> None:
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), image):
            raise InputFileError(f"{path}: could not write the PNG image")


def thumbnail(result: SegmentationResult, match: Match) -> np.ndarray:
    """(h, w, 3) uint8 BGR: the match's neighbourhood, its element pixels in red.

    >>> result = segment_cloud(cloud, templates)  # doctest: +SKIP
    >>> thumbnail(result, result.uncertain()[0]).shape  # doctest: +SKIP
    (168, 128, 3)
    """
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
    goes into matching.json. Returns ``out``. A second run writing the same folder at once
    is refused (:class:`OutputBusyError`).

    >>> result = segment_cloud(cloud, templates)  # doctest: +SKIP
    >>> write_outputs(result, "out/segment", {"cloud": "scan.laz"})  # doctest: +SKIP
    PosixPath('out/segment')
    >>> SegmentOutput("out/segment").read_matching()["operations"]  # doctest: +SKIP
    1220
    """
    out = Path(out)
    with output_lock(out, folder=True):
        _write_folder(result, out, inputs, decisions or {})
    return out


def _write_folder(result: SegmentationResult, out: Path, inputs: dict, decisions: dict[str, bool]) -> None:
    from bridgetwin.io import write_cloud
    from bridgetwin.io.axis import write_axis_csv

    output = SegmentOutput(out)
    output.sections.mkdir(parents=True, exist_ok=True)
    written: set[str] = set()
    index = []
    for view, slicing in result.slicings.items():
        occupied = slicing.stack.reshape(len(slicing.stack), -1).any(axis=1)
        for k, image in enumerate(slicing.images):
            if not occupied[k]:
                continue
            stem = f"{view}_{k:04d}"
            _write_png(output.section_image(stem), image.image)
            _write_png(output.section_image(stem, mapping=True), result.mapping_image(view, k))
            written |= {f"sections/{stem}.png", f"sections/{stem}_mapping.png"}
            index.append({
                "file": f"{stem}.png", "view": view, "section": k, "pixel_size": image.pixel_size,
                "t0": image.t0, "h0": image.h0, "station": image.station, "thickness": image.thickness,
            })
    _write_json(output.section_index, index)
    items = []
    for match in result.uncertain():
        name = f"thumbnails/{match.key.replace(':', '_')}.png"
        _write_png(out / name, thumbnail(result, match))
        written.add(name)
        record = _match_record(result, match, True)
        decision = decisions.get(match.key)
        record["thumbnail"] = name
        record["decision"] = None if decision is None else ("accept" if decision else "reject")
        items.append(record)
    _write_json(output.review, {"items": items})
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
            "skew": result.skew.record(),
        },
        "matches": [_match_record(result, m, k) for m, k in zip(result.matches, result.kept)],
        "instances": [
            {"class": i.class_name, "number": i.number, "side": i.side, "s_min": i.s_min,
             "s_max": i.s_max, "points": i.points}
            for i in result.instances
        ],
        "timings_s": {k: round(v, 3) for k, v in result.timings.items()},
    }
    _write_json(output.matching, matching)
    _write_json(output.instances, instance_records(result))
    write_axis_csv(result.alignment, output.axis)
    write_cloud(result.cloud, output.labeled)
    _remove_stale_images(out, written)


def instance_records(result: SegmentationResult) -> list[dict]:
    """The records of ``instances.json``: per instance its class, number, side, station
    range (metres), points and, from the matches that labeled it, ``template`` (the one
    whose masks hold most of its points; null when no match holds any), ``view``,
    ``anchor`` (the template's design top-left (u, h), metres, or null), ``matched_anchor``
    (median top-left of its matched windows), ``mirrored``, ``share`` of the instance's
    matched points in that template's masks, mean ``score`` and ``matches``.

    >>> records = instance_records(segment_cloud(cloud, templates))  # doctest: +SKIP
    >>> records[0]["class"], records[0]["template"]  # doctest: +SKIP
    ('abutment', 'abutment')
    """
    cloud = result.cloud
    sources = instance_sources(cloud.label, cloud.instance, cloud.classes, result.slicings, result.matches,
                               result.kept, result.templates)
    records = []
    for info in result.instances:
        source = sources.get((info.class_name, info.number))
        record = {"class": info.class_name, "number": info.number, "side": info.side,
                  "s_min": round(info.s_min, 3), "s_max": round(info.s_max, 3), "points": info.points,
                  "template": None, "view": None, "anchor": None, "matched_anchor": None,
                  "mirrored": False, "share": 0.0, "score": None, "matches": 0}
        if source is not None:
            record.update({
                "template": source.template, "view": source.view,
                "anchor": None if source.anchor is None else [round(v, 4) for v in source.anchor],
                "matched_anchor": list(source.matched_anchor), "mirrored": source.mirrored,
                "share": round(source.share, 3), "score": round(source.score, 4), "matches": source.matches,
            })
        records.append(record)
    return records


def _remove_stale_images(out: Path, written: set[str]) -> None:
    """Remove section images and thumbnails of an earlier run that this one did not write
    (fewer sections, other uncertain matches), so the folder shows this run only."""
    for sub in ("sections", "thumbnails"):
        for path in (out / sub).glob("*.png"):
            if f"{sub}/{path.name}" not in written:
                path.unlink(missing_ok=True)


def read_json(path: Path, what: str) -> dict:
    """Read a JSON object of the output folder; :class:`InputFileError` naming it if it is
    missing, broken or not an object.

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> _ = out.matching.write_text(json.dumps({"operations": 3}))
    >>> read_json(out.matching, "matching table")
    {'operations': 3}
    >>> read_json(out.review, "review file")
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.InputFileError: .../review.json: ...
    """
    fix = "re-run `bridgetwin segment` into this folder"
    return check_object(read_json_file(path, what, fix), {}, str(path), fix)


#: an uncertain match in ``review.json``
REVIEW_ITEM_SPEC = {"key": str, "decision": (str, None), "template": str, "class": str, "view": str,
                    "section": int, "station": float, "score": float, "bbox": list, "thumbnail": str}
#: the index of the section images in ``sections/``
SECTION_INDEX = "index.json"
#: an image in ``sections/index.json``
SECTION_SPEC = {"file": str, "view": str, "section": int, "pixel_size": float, "t0": float, "h0": float,
                "station": float}


#: an instance in ``instances.json``
INSTANCE_SPEC = {"class": str, "number": int, "side": str, "s_min": float, "s_max": float, "points": int,
                 "template": (str, None), "view": (str, None), "anchor": (list, None),
                 "matched_anchor": (list, None), "mirrored": bool, "share": float, "score": (float, None),
                 "matches": int}


def instances_path(source: str | Path) -> Path:
    """``instances.json`` of a segment output folder, or ``source`` itself when it is a file.

    >>> instances_path("out/segment/instances.json").as_posix()  # a file is taken as it is
    'out/segment/instances.json'
    """
    source = Path(source)
    return SegmentOutput(source).instances if source.is_dir() else source


def read_instances(source: str | Path) -> list[dict]:
    """``instances.json`` of a segment output (the folder or the file), checked: a list of
    instances as :data:`INSTANCE_SPEC`, each anchor a pair of numbers, each (class, number)
    once.

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> record = {"class": "pier", "number": 1, "side": "", "s_min": 20.1, "s_max": 21.9, "points": 5200,
    ...           "template": "pier", "view": "cross", "anchor": [-1.0, -2.0], "matched_anchor": [-1.02, -2.0],
    ...           "mirrored": False, "share": 0.93, "score": 0.88, "matches": 4}
    >>> _ = out.instances.write_text(json.dumps([record]))
    >>> [(r["class"], r["number"], r["template"]) for r in read_instances(out.folder)]
    [('pier', 1, 'pier')]
    """
    path = instances_path(source)
    fix = "re-run `bridgetwin segment` into this folder"
    records = check_records(read_json_file(path, "instances file", fix), INSTANCE_SPEC, str(path), fix)
    seen = set()
    for record in records:
        name = f"{record['class']} {record['number']}"
        for key in ("anchor", "matched_anchor"):
            value = record[key]
            if value is not None and (len(value) != 2 or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value)):
                raise InputFileError(f"{path}: {key} of {name} must be two numbers (u, h), got {value!r:.60}; {fix}")
        if (record["class"], record["number"]) in seen:
            raise InputFileError(f"{path}: {name} is listed twice; {fix}")
        seen.add((record["class"], record["number"]))
    return records


def read_review(out: str | Path) -> dict:
    """``OUT/review.json``, checked: an object whose ``items`` are uncertain matches, each
    with a decision that is null, "accept" or "reject".

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> item = {"key": "cross:12:bearing:0", "decision": None, "template": "bearing", "class": "bearing",
    ...         "view": "cross", "section": 12, "station": 24.5, "score": 0.62, "bbox": [1.0, -3.0, 1.6, -2.6],
    ...         "thumbnail": "thumbnails/cross_12_bearing_0.png"}
    >>> _ = out.review.write_text(json.dumps({"items": [item]}))
    >>> [(i["key"], i["decision"]) for i in read_review(out.folder)["items"]]
    [('cross:12:bearing:0', None)]
    """
    path = SegmentOutput(out).review
    fix = "re-run `bridgetwin segment` into this folder"
    review = check_object(read_json(path, "review file"), {"items": list}, str(path), fix)
    check_records(review["items"], REVIEW_ITEM_SPEC, f"{path}: items", fix)
    for item in review["items"]:
        if item["decision"] not in (None, "accept", "reject"):
            raise InputFileError(f"{path}: decision {item['decision']!r} of {item['key']} must be null, accept or reject")
    return review


def read_section_index(folder: str | Path) -> list[dict]:
    """``sections/index.json`` of a segment output: pixel size, origin and station of
    every section image.

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> out.sections.mkdir()
    >>> entry = {"file": "cross_0012.png", "view": "cross", "section": 12, "pixel_size": 0.1, "t0": -8.0,
    ...          "h0": 1.0, "station": 24.5, "thickness": 1.0}
    >>> _ = out.section_index.write_text(json.dumps([entry]))
    >>> [(e["file"], e["pixel_size"]) for e in read_section_index(out.sections)]
    [('cross_0012.png', 0.1)]
    """
    path = Path(folder) / SECTION_INDEX
    fix = "re-run `bridgetwin segment` to rewrite the sections"
    return check_records(read_json_file(path, "section index", fix), SECTION_SPEC, str(path), fix)


def read_decisions(out: str | Path) -> dict[str, bool]:
    """Decisions already taken in ``OUT/review.json``: match key -> accepted.

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> item = {"key": "cross:12:bearing:0", "decision": None, "template": "bearing", "class": "bearing",
    ...         "view": "cross", "section": 12, "station": 24.5, "score": 0.62, "bbox": [1.0, -3.0, 1.6, -2.6],
    ...         "thumbnail": "thumbnails/cross_12_bearing_0.png"}
    >>> _ = out.review.write_text(json.dumps({"items": [item]}))
    >>> read_decisions(out.folder)
    {}
    >>> record_decision(out.folder, "cross:12:bearing:0", accept=False)
    >>> read_decisions(out.folder)
    {'cross:12:bearing:0': False}
    """
    if not SegmentOutput(out).review.is_file():
        return {}
    items = read_review(out)["items"]
    return {item["key"]: item["decision"] == "accept" for item in items if item["decision"]}


def record_decision(out: str | Path, key: str, accept: bool) -> None:
    """Store one decision in ``OUT/review.json`` at once (atomically), so an interrupted
    review keeps every decision taken so far.

    >>> import json, tempfile
    >>> out = SegmentOutput(tempfile.mkdtemp())
    >>> item = {"key": "cross:12:bearing:0", "decision": None, "template": "bearing", "class": "bearing",
    ...         "view": "cross", "section": 12, "station": 24.5, "score": 0.62, "bbox": [1.0, -3.0, 1.6, -2.6],
    ...         "thumbnail": "thumbnails/cross_12_bearing_0.png"}
    >>> _ = out.review.write_text(json.dumps({"items": [item]}))
    >>> record_decision(out.folder, "cross:12:bearing:0", accept=True)
    >>> read_review(out.folder)["items"][0]["decision"]
    'accept'
    """
    review = read_review(out)
    for item in review["items"]:
        if item["key"] == key:
            item["decision"] = "accept" if accept else "reject"
    _write_json(SegmentOutput(out).review, review)
