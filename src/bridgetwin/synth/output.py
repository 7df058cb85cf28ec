"""A synthetic bridge data set on disk: the scan, the ground truth and the templates.

Layout of the folder::

    scan.laz                  simulated scan, ground-truth class and instance per point
    truth/<class>_<n>.ply     one closed mesh per element instance (and ground_1.ply)
    truth/axis.csv            the axis polyline (deck top centreline), x,y,z
    truth/truth.json          class table, instance counts, bridge parameters, CRS
    templates/<name>.png|.mask.png|.json   design cross-section templates
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.classes import DEFAULT_CLASSES
from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import PointCloud, Template
from bridgetwin.io.atomic import atomic_path
from bridgetwin.synth.bridge import SynthBridge

TRUTH_VERSION = 1


@dataclass(frozen=True)
class SynthWritten:
    """What :func:`write_synth` wrote: paths and counts."""

    folder: Path
    scan: Path | None
    points: int
    meshes: int
    templates: int
    counts: dict[str, int]


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # "inf": JSON has no infinity
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, dict):  # a family bridge's parts
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def truth_record(bridge: SynthBridge, cloud: PointCloud | None = None) -> dict:
    """The content of ``truth.json``: class table, counts per class, parameters, CRS,
    support and pier stations (metres), and points per class when a scan is given."""
    params = {k: _jsonable(v) for k, v in asdict(bridge.params).items()}
    for part in ("geometry", "deck", "pier", "abutment", "barrier"):  # which type each part is
        if part in params:
            params[part] = {"type": type(getattr(bridge.params, part)).__name__, **params[part]}
    record = {
        "version": TRUTH_VERSION,
        "crs": getattr(bridge.params, "crs", None),
        "classes": {str(k): v for k, v in (cloud.classes if cloud is not None else DEFAULT_CLASSES).items()},
        "instances": bridge.counts(),
        "elements": [e.name for e in bridge.elements],
        "pier_stations": list(bridge.pier_stations),
        "support_stations": list(bridge.support_stations),
        "axis_length": bridge.alignment.length,
        "params": params,
    }
    if bridge.design_stations:
        record["design_stations"] = dict(bridge.design_stations)
    if cloud is not None and cloud.label is not None:
        ids, number = np.unique(cloud.label, return_counts=True)
        record["points"] = int(len(cloud))
        record["points_per_class"] = {
            cloud.classes.get(int(i), f"class_{int(i)}"): int(n) for i, n in zip(ids, number)
        }
    return record


def read_truth(folder: str | Path) -> dict:
    """``truth.json`` of a synthetic data set folder (or of its ``truth/`` folder)."""
    folder = Path(folder)
    path = folder / "truth.json" if (folder / "truth.json").is_file() else folder / "truth" / "truth.json"
    if not path.is_file():
        raise InputFileError(f"{folder}: no truth/truth.json; make one with `bridgetwin synth`")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise InputFileError(f"{path}: broken JSON ({error}); regenerate it with `bridgetwin synth`") from None


def write_synth(
    bridge: SynthBridge,
    folder: str | Path,
    cloud: PointCloud | None = None,
    templates: list[Template] | None = None,
) -> SynthWritten:
    """Write the truth meshes, axis, truth.json, templates and (if given) the scan."""
    from bridgetwin.io import write_cloud
    from bridgetwin.io.axis import write_axis_csv
    from bridgetwin.io.mesh import write_mesh
    from bridgetwin.io.templates import write_template

    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"{folder}: exists and is not a folder; give an output folder")
    truth = folder / "truth"
    truth.mkdir(parents=True, exist_ok=True)
    for mesh in (*bridge.elements, bridge.terrain):
        write_mesh(mesh, truth / f"{mesh.name}.ply")
    write_axis_csv(bridge.alignment, truth / "axis.csv")
    for template in templates or []:
        write_template(template, folder / "templates")
    scan = None
    if cloud is not None:
        scan = write_cloud(cloud, folder / "scan.laz")
    with atomic_path(truth / "truth.json") as tmp:
        tmp.write_text(json.dumps(truth_record(bridge, cloud), indent=2))
    return SynthWritten(
        folder=folder,
        scan=scan,
        points=0 if cloud is None else len(cloud),
        meshes=len(bridge.elements),
        templates=len(templates or []),
        counts=bridge.counts(),
    )
