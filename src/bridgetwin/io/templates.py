"""Template files: ``NAME.png`` (8-bit grey section image), ``NAME.mask.png`` (element
mask, non-zero = element) and ``NAME.json`` (the sidecar).

Sidecar keys: ``class`` (str, required), ``pixel_size`` (metres, required), ``view``
("cross" | "longitudinal", default "cross"), ``mask`` (file name, default NAME.mask.png),
``expected_count`` (int or null), ``rotation_deg`` ([min, max], default [0, 0]),
``scale`` ([min, max], default [1, 1]), ``anchor`` ([t, h] of the top-left corner or null),
``offset`` (a longitudinal template's slab offset t in metres, or null), ``anchor_xyz``
([x, y, z] of the anchor in the project CRS for a derived template, or null), ``section``
(the exact design section: GeoJSON-style polygons, each [outer ring, hole rings ...], in
metres from the top-left corner, right and up; a design template carries it, a cut or
derived one does not), ``depth`` and ``top_depth`` (how far the element, and its top at
the road's level, reach along the axis in metres, or null). :data:`SIDECAR` checks each;
a sidecar of another shape is a TemplateError naming the key.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import cv2
import numpy as np

from bridgetwin.core.errors import TemplateError
from bridgetwin.core.names import check_name
from bridgetwin.core.types import MAX_COORDINATE, MAX_EXPECTED_COUNT, Template
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.schema import (
    Spec,
    choice,
    file_name,
    integer,
    number,
    numbers,
    optional,
    parse_metadata,
    polygons,
    text,
)


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_problem(data: bytes) -> str | None:
    """What is wrong with the chunk structure of PNG ``data`` (a chunk cut off or failing
    its CRC, no IEND), or None. Checked before decoding, so a damaged file is one error
    line rather than libpng's messages on stderr."""
    if not data.startswith(_PNG_SIGNATURE):
        return "no PNG signature"
    position = len(_PNG_SIGNATURE)
    while position + 12 <= len(data):
        length = int.from_bytes(data[position : position + 4], "big")
        kind = data[position + 4 : position + 8]
        end = position + 12 + length
        if end > len(data):
            return f"chunk {kind!r} is cut off"
        if zlib.crc32(data[position + 4 : end - 4]) != int.from_bytes(data[end - 4 : end], "big"):
            return f"chunk {kind!r} fails its CRC"
        if kind == b"IEND":
            return None
        position = end
    return "no IEND chunk (the file is truncated)"


def _read_png(path: Path, sidecar: Path) -> np.ndarray:
    """The 8-bit grey image ``path`` that ``sidecar`` names (for the messages)."""
    if not path.is_file():
        raise TemplateError(
            f"{path}: file not found; the template sidecar {sidecar.name} needs its PNG image and mask beside it"
        )
    problem = _png_problem(path.read_bytes())
    if problem is not None:
        raise TemplateError(f"{path}: not a readable PNG image ({problem}); re-export it as 8-bit PNG")
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise TemplateError(f"{path}: not a readable PNG image; re-export it as 8-bit PNG")
    return image


#: What each sidecar key may hold (see the module docstring); checked before use.
#: metres from the axis: a template's window lies this near it at most (no bridge's
#: element stands kilometres off its axis; a corrupt sidecar's 1e300 would)
MAX_ANCHOR = 10_000.0

SIDECAR: Spec = {
    "class": text,
    "pixel_size": number(above=0.0),
    "view": choice("cross", "longitudinal"),
    "image": file_name,
    "mask": file_name,
    "expected_count": optional(integer(low=1, high=MAX_EXPECTED_COUNT)),
    "rotation_deg": numbers(2, ordered=True, low=-180.0, high=180.0),
    "scale": numbers(2, ordered=True, above=0.0, high=10.0),
    "anchor": optional(numbers(2, low=-MAX_ANCHOR, high=MAX_ANCHOR)),
    "offset": optional(number(low=-MAX_ANCHOR, high=MAX_ANCHOR)),
    "anchor_xyz": optional(numbers(3, low=-MAX_COORDINATE, high=MAX_COORDINATE)),
    "section": optional(polygons()),
    "depth": optional(number(above=0.0, high=MAX_ANCHOR)),
    "top_depth": optional(number(above=0.0, high=MAX_ANCHOR)),
}


def read_template(sidecar: str | Path) -> Template:
    """Read a template from its JSON sidecar (the PNG and mask lie beside it)."""
    sidecar = Path(sidecar)
    if not sidecar.is_file():
        raise TemplateError(f"{sidecar}: template sidecar not found")
    try:
        data = sidecar.read_bytes()
    except OSError as error:
        raise TemplateError(f"{sidecar}: cannot read the sidecar ({error.strerror}); check its permissions") from None
    meta = parse_metadata(
        data,
        SIDECAR,
        where=f"{sidecar}: the template sidecar",
        remedy="fix it or cut the template again (bridgetwin template cut)",
        required=("class", "pixel_size"),
        error=TemplateError,
    )
    stem = sidecar.name[: -len(".json")]
    image = _read_png(sidecar.with_name(meta.get("image", f"{stem}.png")), sidecar)
    mask = _read_png(sidecar.with_name(meta.get("mask", f"{stem}.mask.png")), sidecar) > 0
    if mask.shape != image.shape:
        raise TemplateError(
            f"{sidecar}: mask {mask.shape} and image {image.shape} differ in size; redraw the mask"
        )
    if not mask.any():
        raise TemplateError(f"{sidecar}: the element mask is empty; mark the element's pixels in the mask")
    return Template(
        image=image,
        mask=mask,
        class_name=meta["class"],
        pixel_size=meta["pixel_size"],
        view=meta.get("view", "cross"),
        name=stem,
        expected_count=meta.get("expected_count"),
        rotation_range=meta.get("rotation_deg", (0.0, 0.0)),
        scale_range=meta.get("scale", (1.0, 1.0)),
        anchor=meta.get("anchor"),
        offset=meta.get("offset"),
        anchor_xyz=meta.get("anchor_xyz"),
        section=meta.get("section"),
        depth=meta.get("depth"),
        top_depth=meta.get("top_depth"),
    )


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
    if folder.exists() and not folder.is_dir():
        raise TemplateError(f"{folder}: is a file, not a templates folder; give a folder")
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
        "anchor_xyz": None if template.anchor_xyz is None else list(template.anchor_xyz),
        "depth": template.depth,
        "top_depth": template.top_depth,
    }
    if template.section is not None:
        meta["section"] = [[np.round(ring, 6).tolist() for ring in polygon] for polygon in template.section]
    for suffix, image in ((".png", template.image), (".mask.png", template.mask.astype(np.uint8) * 255)):
        with atomic_path(folder / f"{stem}{suffix}") as tmp:
            if not cv2.imwrite(str(tmp), image):
                raise TemplateError(f"{folder / (stem + suffix)}: could not write the PNG")
    sidecar = folder / f"{stem}.json"
    with atomic_path(sidecar) as tmp:
        tmp.write_text(json.dumps(meta, indent=2))
    return sidecar
