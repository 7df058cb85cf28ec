"""Meshing from files to files: what ``bridgetwin mesh`` and the pipeline run."""

from __future__ import annotations

from pathlib import Path

from bridgetwin.core.errors import MeshError, ParameterError, PartialResultError
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.objects import MeshResult, hints_from_templates, mesh_cloud, resolve_method


def mesh_files(
    labeled: str | Path,
    output: str | Path,
    method: str = "auto",
    axis: str | Path | None = None,
    templates: str | Path | None = None,
    config: MeshConfig = MeshConfig(),
    progress=None,
    allow_partial: bool = False,
    instances: str | Path | None = None,
) -> list[MeshResult]:
    """Mesh every instance of the labeled cloud file into folder ``output``.

    axis : axis CSV, needed by the sweep and by elements that follow the axis
    templates : template folder; the matched masks give the sweep profiles
    config : the options, partition cells and overlap and simplification among them
    instances : the segment's ``instances.json`` (or its output folder), naming the
        template that made each instance; None = the one beside ``labeled`` when it sits
        in a segment output folder, else the template is guessed from the offsets
    allow_partial : when some instances fail, return instead of raising
        :class:`PartialResultError` (the meshes made are written either way)
    Every option is checked before the cloud is read. When every instance fails the index
    is written (it says why) and :class:`MeshError` is raised.

    >>> results = mesh_files("out/segment/labeled.laz", "out/meshes", axis="out/segment/axis.csv",
    ...                      templates="templates")  # doctest: +SKIP
    >>> [r.name for r in results if not r.ok]  # doctest: +SKIP
    []
    """
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.io.axis import read_axis_csv
    from bridgetwin.io.registry import read_cloud
    from bridgetwin.io.lock import output_lock
    from bridgetwin.io.templates import read_templates
    from bridgetwin.mesh.folder import write_results

    check_mesh_options(method)
    if templates is not None and axis is None:
        raise ParameterError("templates: the sweep needs the axis as well; give the axis CSV")
    frame = axis_frame(read_axis_csv(axis)) if axis is not None else None
    template_list = read_templates(templates) if templates is not None else None
    made = _instances_made(labeled, instances) if template_list else None
    cloud = read_cloud(labeled)
    hints = hints_from_templates(cloud, template_list, frame, made) if template_list else {}
    results = mesh_cloud(cloud, method, frame, hints, config, progress=progress)
    with output_lock(output, folder=True):
        write_results(results, output)
    check_failures(results, output, allow_partial)
    return results


def _instances_made(labeled: str | Path, instances: str | Path | None) -> list[dict] | None:
    """The records of the segment's ``instances.json``: the one given, else the one beside
    the labeled cloud, else None."""
    from bridgetwin.segment.folder import SegmentOutput, read_instances

    if instances is None:
        beside = SegmentOutput(Path(labeled).parent).instances
        return read_instances(beside) if beside.is_file() else None
    return read_instances(instances)


def check_mesh_options(method: str) -> None:
    """Raise :class:`ParameterError` for a method that does not exist; the pipeline calls
    it before any data is read (a :class:`MeshConfig` checks its options when made).

    >>> check_mesh_options("auto")
    >>> check_mesh_options("marching")
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.ParameterError: ...
    """
    resolve_method(method, "", None)


def check_failures(results: list[MeshResult], output: str | Path, allow_partial: bool) -> None:
    """Raise when every instance failed, or some did and ``allow_partial`` is False.

    >>> failed = MeshResult("bearing", 3, "partition", None, points=4, seconds=0.0, error="too few points")
    >>> check_failures([failed], "out/meshes", allow_partial=True)
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.MeshError: out/meshes/meshes.json: every one of 1 instances failed to mesh (bearing_3: too few points)
    """
    failed = [r for r in results if not r.ok]
    if not failed:
        return
    reasons = "; ".join(f"{r.name}: {r.error}" for r in failed[:3]) + ("; ..." if len(failed) > 3 else "")
    from bridgetwin.mesh.folder import MeshOutput

    index = MeshOutput(output).index
    if len(failed) == len(results):
        raise MeshError(f"{index}: every one of {len(results)} instances failed to mesh ({reasons})")
    if not allow_partial:
        raise PartialResultError(
            f"{index}: {len(failed)} of {len(results)} instances failed to mesh ({reasons}); the other "
            f"{len(results) - len(failed)} are written; pass --allow-partial to accept this"
        )
