"""Segmentation from files to files: what ``bridgetwin segment`` and ``bridgetwin review``
run. Reads inputs, calls :func:`bridgetwin.segment.objects.segment_cloud`, writes the output
folder (:mod:`bridgetwin.segment.folder`)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from bridgetwin.core.config import config_from_table
from bridgetwin.core.errors import InputFileError, ParameterError, SegmentationError, TemplateError
from bridgetwin.core.schema import check_object
from bridgetwin.core.types import Template
from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.folder import SegmentOutput, read_decisions, read_json, write_outputs
from bridgetwin.segment.objects import SegmentationResult, check_template_size, segment_cloud
from bridgetwin.segment.templates import DeriveConfig, derive_at_stations


def check_sidecars(templates_dir: str | Path) -> None:
    """Raise :class:`TemplateError` for a template image without its JSON sidecar.

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "pier.png").write_bytes(b"")
    >>> check_sidecars(folder)
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.TemplateError: .../pier.png: template image without its JSON sidecar; add NAME.json (class, pixel_size) or remove the image
    """
    folder = Path(templates_dir)
    if not folder.is_dir():
        return  # read_templates names the missing folder
    images = {p.name[: -len(".mask.png")] if p.name.endswith(".mask.png") else p.stem for p in folder.glob("*.png")}
    referenced: set[str] = set()
    for sidecar in folder.glob("*.json"):
        referenced.add(sidecar.stem)
        try:
            meta = json.loads(sidecar.read_text())
        except (OSError, ValueError, RecursionError):
            continue  # read_templates reports the broken sidecar (or the folder of that name)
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


def check_template_classes(templates: list[Template], ontology, where: str) -> None:
    """Raise :class:`TemplateError` for a template whose class the ontology lacks: its
    labels could never become model elements.

    >>> import numpy as np
    >>> from bridgetwin.model.ontology import load_ontology
    >>> box = np.ones((4, 4), bool)
    >>> ufo = Template(box.astype(np.uint8) * 255, box, "spaceship", 0.1, name="ufo")
    >>> check_template_classes([ufo], load_ontology(), "templates")
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.TemplateError: templates: template ufo has class 'spaceship', which the ontology ... does not know (known: ...); rename the class or add it to the ontology
    """
    for template in templates:
        if not ontology.has_element(template.class_name):
            known = ", ".join(sorted(e.key for e in ontology.elements))
            raise TemplateError(
                f"{where}: template {template.name} has class '{template.class_name}', which the ontology "
                f"{ontology.source} does not know (known: {known}); rename the class or add it to the ontology"
            )


def segment_files(
    cloud_path: str | Path,
    templates_dir: str | Path,
    out: str | Path,
    axis_path: str | Path | None = None,
    config: SegmentConfig = SegmentConfig(),
    decisions: dict[str, bool] | None = None,
    ontology_path: str | Path | None = None,
) -> SegmentationResult:
    """Segment the cloud file with the templates folder into ``out``.

    Every input is read and the whole segmentation runs before anything is written, so a
    bad input leaves ``out`` untouched. Decisions already in ``out/review.json`` are kept.

    >>> result = segment_files("scan.laz", "templates", "out/segment")  # doctest: +SKIP
    >>> len(result.matches), len(result.uncertain())  # doctest: +SKIP
    (412, 3)
    """
    from bridgetwin.axis.read import read_alignment
    from bridgetwin.io import read_cloud
    from bridgetwin.io.templates import read_templates

    from bridgetwin.model.ontology import load_ontology

    check_sidecars(templates_dir)
    templates = read_templates(templates_dir)
    check_template_classes(templates, load_ontology(ontology_path), str(templates_dir))
    for template in templates:  # before the (long) read of the cloud
        check_template_size(template, config)
    alignment = None if axis_path is None else read_alignment(axis_path)
    cloud = read_cloud(cloud_path)
    known = {**read_decisions(out), **(decisions or {})}
    result = segment_cloud(cloud, templates, alignment, config, known)
    if result.cloud.label is None or not (result.cloud.label > 0).any():
        raise SegmentationError(
            f"{cloud_path}: no template matched anywhere, so no point is labeled and nothing was "
            f"written to {out}; check that the templates in {templates_dir} show this bridge at its "
            "pixel size, or lower t2"
        )
    inputs = {
        "cloud": str(Path(cloud_path).resolve()),
        "templates": str(Path(templates_dir).resolve()),
        "axis": None if axis_path is None else str(Path(axis_path).resolve()),
        "config": asdict(config),  # one table per group
    }
    write_outputs(result, out, inputs, known)
    return result


def relabel(out: str | Path) -> SegmentationResult:
    """Re-run the segmentation recorded in ``out/matching.json`` with the axis it used and
    the decisions of ``out/review.json``, rewriting the outputs. The recorded options
    (one table per group; flat, as older folders hold them, read too) are checked as any
    other's.

    >>> record_decision("out/segment", "cross:12:bearing:0", accept=False)  # doctest: +SKIP
    >>> result = relabel("out/segment")  # doctest: +SKIP
    """
    output = SegmentOutput(out)
    path = output.matching
    fix = "re-run `bridgetwin segment`"
    matching = check_object(read_json(path, "matching table"), {"inputs": dict}, str(path), fix)
    inputs = check_object(matching["inputs"], INPUTS_SPEC, f"{path}: inputs", fix)
    try:
        config = config_from_table(SegmentConfig, inputs["config"], f"{path}: inputs.config")
    except ParameterError as error:
        raise InputFileError(f"{error}; {fix}") from None
    return segment_files(inputs["cloud"], inputs["templates"], output.folder, output.axis, config)


#: what ``matching.json`` records of the run, so that a review can redo it
INPUTS_SPEC = {"cloud": str, "templates": str, "axis": (str, None), "config": dict}


def derive_files(
    labeled: list[str | Path],
    stations: list[float],
    output: str | Path,
    axis_path: str | Path | None = None,
    config: DeriveConfig = DeriveConfig(),
    ontology_path: str | Path | None = None,
) -> list[Template]:
    """Derive templates from labeled clouds at ``stations`` into folder ``output``.

    The axis is read from ``axis_path``, else from ``axis.csv`` beside the first cloud,
    else estimated from it. Classes the ontology marks as no part of the bridge get no
    template. Every template is checked before the first is written: a name already in
    ``output`` raises :class:`TemplateError` and nothing is written.

    >>> templates = derive_files(["out/segment/labeled.laz"], [24.0, 60.0], "derived")  # doctest: +SKIP
    >>> sorted({t.class_name for t in templates})[:3]  # doctest: +SKIP
    ['abutment', 'bearing', 'box_girder']
    """
    from bridgetwin.axis.estimate import estimate_axis
    from bridgetwin.axis.read import read_alignment
    from bridgetwin.io import read_cloud
    from bridgetwin.io.lock import output_lock
    from bridgetwin.io.templates import template_paths, write_template
    from bridgetwin.model.ontology import load_ontology

    if not labeled or not stations:
        raise ParameterError("template derive: give at least one labeled cloud and one --station")
    ontology = load_ontology(ontology_path)
    skip = frozenset(e.key for e in ontology.elements if not e.structural)
    clouds = [read_cloud(path) for path in labeled]
    beside = SegmentOutput(Path(labeled[0]).parent).axis
    if axis_path is not None:
        alignment = read_alignment(axis_path)
    elif beside.is_file():
        alignment = read_alignment(beside)
    else:
        alignment = estimate_axis(clouds[0])
    templates = derive_at_stations(clouds, alignment, [float(s) for s in stations], config, skip)
    check_template_classes(templates, ontology, ", ".join(map(str, labeled)))
    for template in templates:
        existing = [path for path in template_paths(output, template.name) if path.exists()]
        if existing:
            raise TemplateError(f"{existing[0]}: a template of this name exists; remove it or derive into another folder")
    with output_lock(output, folder=True):
        for template in templates:
            write_template(template, output, overwrite=False)
    return templates
