"""Meshing from files to files: what ``bridgetwin mesh`` and the pipeline run."""

from __future__ import annotations

from pathlib import Path

from bridgetwin.core.errors import ParameterError
from bridgetwin.mesh.stage import MeshResult, hints_from_templates, mesh_cloud, resolve_method


def mesh_files(
    labeled: str | Path,
    output: str | Path,
    method: str = "auto",
    axis: str | Path | None = None,
    templates: str | Path | None = None,
    cells: tuple[int, int, int] | None = None,
    overlap: float | None = None,
    simplify: bool = True,
    progress=None,
) -> list[MeshResult]:
    """Mesh every instance of the labeled cloud file into folder ``output``.

    axis : axis CSV, needed by the sweep and by elements that follow the axis
    templates : template folder; the matched masks give the sweep profiles
    Every option is checked before the cloud is read.
    """
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.io.axis import read_axis_csv
    from bridgetwin.io.registry import read_cloud
    from bridgetwin.io.templates import read_templates
    from bridgetwin.mesh.folder import write_results

    resolve_method(method, "", None)
    if cells is not None and (len(cells) != 3 or min(cells) < 1):
        raise ParameterError(f"cells: expected three integers >= 1 like 20,2,1, got {cells!r}")
    if overlap is not None and overlap < 0:
        raise ParameterError(f"overlap: must be >= 0 metres, got {overlap}")
    if templates is not None and axis is None:
        raise ParameterError("templates: the sweep needs the axis as well; give the axis CSV")
    frame = axis_frame(read_axis_csv(axis)) if axis is not None else None
    template_list = read_templates(templates) if templates is not None else None
    cloud = read_cloud(labeled)
    hints = hints_from_templates(cloud, template_list, frame) if template_list else {}
    results = mesh_cloud(
        cloud, method, frame, hints, cells=cells, overlap=overlap, simplify=simplify, progress=progress
    )
    write_results(results, output)
    return results
