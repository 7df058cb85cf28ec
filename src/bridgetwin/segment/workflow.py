"""Segmentation from files to files: what ``bridgetwin segment`` and ``bridgetwin review``
run. Reads inputs, calls :func:`bridgetwin.segment.run.segment_cloud`, writes the output
folder (:mod:`bridgetwin.segment.files`)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from bridgetwin.core.errors import InputFileError, TemplateError
from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.files import read_decisions, read_json, write_outputs
from bridgetwin.segment.run import SegmentationResult, segment_cloud


def check_sidecars(templates_dir: str | Path) -> None:
    """Raise :class:`TemplateError` for a template image without its JSON sidecar."""
    folder = Path(templates_dir)
    if not folder.is_dir():
        return  # read_templates names the missing folder
    images = {p.name[: -len(".mask.png")] if p.name.endswith(".mask.png") else p.stem for p in folder.glob("*.png")}
    referenced: set[str] = set()
    for sidecar in folder.glob("*.json"):
        referenced.add(sidecar.stem)
        try:
            meta = json.loads(sidecar.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue  # read_templates reports the broken sidecar
        if isinstance(meta, dict):
            for key in ("image", "mask"):
                if isinstance(meta.get(key), str):
                    name = meta[key]
                    referenced.add(name[: -len(".mask.png")] if name.endswith(".mask.png") else Path(name).stem)
    lonely = sorted(images - referenced)
    if lonely:
        raise TemplateError(
            f"{folder / (lonely[0] + '.png')}: template image without its JSON sidecar; "
            "add NAME.json (class, pixel_size) or remove the image"
        )


def segment_files(
    cloud_path: str | Path,
    templates_dir: str | Path,
    out: str | Path,
    axis_path: str | Path | None = None,
    config: SegmentConfig = SegmentConfig(),
    decisions: dict[str, bool] | None = None,
) -> SegmentationResult:
    """Segment the cloud file with the templates folder into ``out``.

    Every input is read and the whole segmentation runs before anything is written, so a
    bad input leaves ``out`` untouched. Decisions already in ``out/review.json`` are kept.
    """
    from bridgetwin.axis.read import read_alignment
    from bridgetwin.io import read_cloud
    from bridgetwin.io.templates import read_templates

    check_sidecars(templates_dir)
    templates = read_templates(templates_dir)
    alignment = None if axis_path is None else read_alignment(axis_path)
    cloud = read_cloud(cloud_path)
    known = {**read_decisions(out), **(decisions or {})}
    result = segment_cloud(cloud, templates, alignment, config, known)
    inputs = {
        "cloud": str(Path(cloud_path).resolve()),
        "templates": str(Path(templates_dir).resolve()),
        "axis": None if axis_path is None else str(Path(axis_path).resolve()),
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
    }
    write_outputs(result, out, inputs, known)
    return result


def relabel(out: str | Path) -> SegmentationResult:
    """Re-run the segmentation recorded in ``out/matching.json`` with the axis it used and
    the decisions of ``out/review.json``, rewriting the outputs."""
    out = Path(out)
    matching = read_json(out / "matching.json", "matching table")
    try:
        inputs = matching["inputs"]
        config = SegmentConfig(**{
            k: (tuple(v) if isinstance(v, list) else v) for k, v in inputs["config"].items()
        })
    except (KeyError, TypeError) as error:
        raise InputFileError(f"{out / 'matching.json'}: lacks its inputs ({error}); re-run `bridgetwin segment`") from None
    return segment_files(inputs["cloud"], inputs["templates"], out, out / "axis.csv", config)
