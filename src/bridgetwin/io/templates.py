"""Template files: ``NAME.png`` (8-bit grey section image), ``NAME.mask.png`` (element
mask, non-zero = element) and ``NAME.json`` (the sidecar).

Sidecar keys: ``class`` (str, required), ``pixel_size`` (metres, required), ``view``
("cross" | "longitudinal", default "cross"), ``mask`` (file name, default NAME.mask.png),
``expected_count`` (int or null), ``rotation_deg`` ([min, max], default [0, 0]),
``scale`` ([min, max], default [1, 1]), ``anchor`` ([t, h] of the top-left corner or null),
``offset`` (a longitudinal template's slab offset t in metres, or null).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from bridgetwin.core.errors import TemplateError
from bridgetwin.core.names import check_name
from bridgetwin.core.types import Template
from bridgetwin.io.atomic import atomic_path


def _read_png(path: Path) -> np.ndarray:
    if not path.is_file():
        raise TemplateError(f"{path}: file not found; a template needs its PNG and JSON sidecar")
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise TemplateError(f"{path}: not a readable PNG image; re-export it as 8-bit PNG")
    return image


def read_template(sidecar: str | Path) -> Template:
    """Read a template from its JSON sidecar (the PNG and mask lie beside it)."""
    sidecar = Path(sidecar)
    if not sidecar.is_file():
        raise TemplateError(f"{sidecar}: template sidecar not found")
    try:
        meta = json.loads(sidecar.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise TemplateError(f"{sidecar}: broken JSON sidecar ({error}); fix or regenerate it") from None
    if not isinstance(meta, dict):
        raise TemplateError(f"{sidecar}: the sidecar must be a JSON object")
    for key in ("class", "pixel_size"):
        if key not in meta:
            raise TemplateError(f"{sidecar}: sidecar lacks the required key '{key}'")
    stem = sidecar.name[: -len(".json")]
    image = _read_png(sidecar.with_name(meta.get("image", f"{stem}.png")))
    mask = _read_png(sidecar.with_name(meta.get("mask", f"{stem}.mask.png"))) > 0
    if mask.shape != image.shape:
        raise TemplateError(
            f"{sidecar}: mask {mask.shape} and image {image.shape} differ in size; redraw the mask"
        )
    try:
        return Template(
            image=image,
            mask=mask,
            class_name=str(meta["class"]),
            pixel_size=float(meta["pixel_size"]),
            view=meta.get("view", "cross"),
            name=stem,
            expected_count=meta.get("expected_count"),
            rotation_range=tuple(float(v) for v in meta.get("rotation_deg", (0.0, 0.0))),
            scale_range=tuple(float(v) for v in meta.get("scale", (1.0, 1.0))),
            anchor=None if meta.get("anchor") is None else tuple(float(v) for v in meta["anchor"]),
            offset=None if meta.get("offset") is None else float(meta["offset"]),
        )
    except (TypeError, ValueError) as error:
        raise TemplateError(f"{sidecar}: a sidecar value has the wrong type ({error})") from None


def read_templates(folder: str | Path) -> list[Template]:
    """Every template (``*.json`` sidecar) in ``folder``, sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise TemplateError(f"{folder}: templates folder not found")
    sidecars = sorted(folder.glob("*.json"))
    if not sidecars:
        raise TemplateError(
            f"{folder}: no templates (*.json sidecars) found; cut some with `bridgetwin template cut`"
        )
    return [read_template(path) for path in sidecars]


def template_paths(folder: str | Path, name: str) -> tuple[Path, Path, Path]:
    """The files of template ``name`` in ``folder``: image, mask and sidecar. ``name``
    must be a safe file name (:func:`bridgetwin.core.names.check_name`)."""
    check_name(name, "template name", TemplateError)
    return tuple(Path(folder) / f"{name}{suffix}" for suffix in (".png", ".mask.png", ".json"))


def write_template(template: Template, folder: str | Path, overwrite: bool = True) -> Path:
    """Write ``template`` as NAME.png, NAME.mask.png and NAME.json into ``folder``.

    With ``overwrite`` False an existing template of that name raises
    :class:`TemplateError` and nothing is written.
    """
    folder = Path(folder)
    existing = [path for path in template_paths(folder, template.name) if path.exists()]
    if existing and not overwrite:
        raise TemplateError(f"{existing[0]}: a template of this name exists; remove it or write to another folder")
    folder.mkdir(parents=True, exist_ok=True)
    stem = template.name
    meta = {
        "class": template.class_name,
        "pixel_size": template.pixel_size,
        "view": template.view,
        "mask": f"{stem}.mask.png",
        "expected_count": template.expected_count,
        "rotation_deg": list(template.rotation_range),
        "scale": list(template.scale_range),
        "anchor": None if template.anchor is None else list(template.anchor),
        "offset": template.offset,
    }
    for suffix, image in ((".png", template.image), (".mask.png", template.mask.astype(np.uint8) * 255)):
        with atomic_path(folder / f"{stem}{suffix}") as tmp:
            if not cv2.imwrite(str(tmp), image):
                raise TemplateError(f"{folder / (stem + suffix)}: could not write the PNG")
    sidecar = folder / f"{stem}.json"
    with atomic_path(sidecar) as tmp:
        tmp.write_text(json.dumps(meta, indent=2))
    return sidecar
