"""Command line: one command per stage. It parses arguments and calls the library; every
:class:`BridgetwinError` becomes one line on stderr and exit code 2 (3 for a partial
result), a usage error (unknown option or command) exit code 64, Ctrl-C 130. Global
options: ``--version``, ``-q`` / ``-v``; ``--json`` on every command that reports
something. How it shows things lives in :mod:`bridgetwin.terminal`."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import typer
import typer.core
from rich.console import Console

from bridgetwin.core.errors import BridgetwinError
from bridgetwin.terminal import EXIT_INTERRUPTED, EXIT_USAGE, Terminal
from bridgetwin.terminal import report as _emit

# click's UsageError as typer bundles it (BadParameter, NoSuchOption, ... derive from it)
UsageError = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


class _Commands(typer.core.TyperGroup):
    """The command group; a usage error anywhere under it exits with EXIT_USAGE (64), so
    scripts tell a wrong command line from data that cannot work (2)."""

    def make_context(self, *args, **kwargs):
        try:
            return super().make_context(*args, **kwargs)
        except UsageError as error:
            error.exit_code = EXIT_USAGE
            raise

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except UsageError as error:
            error.exit_code = EXIT_USAGE
            raise


app = typer.Typer(
    cls=_Commands,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Point clouds of bridges to IFC 4.3 models.",
)
evaluate_app = typer.Typer(no_args_is_help=True, help="Compare results with ground truth.")
template_app = typer.Typer(no_args_is_help=True, help="Make element templates.")
app.add_typer(evaluate_app, name="evaluate")
app.add_typer(template_app, name="template")

console = Console(stderr=True)
terminal = Terminal(console)
_JSON = typer.Option(False, "--json", help="Print the result as JSON on stdout.")


def _said(line: str) -> None:
    """A result line for people (stderr, wrapped softly; silent with -q)."""
    console.print(line, soft_wrap=True)


def _print_version(value: bool) -> None:
    if value:
        from bridgetwin import __version__

        print(f"bridgetwin {__version__}")
        raise typer.Exit()


@app.callback()
def global_options(
    version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
    ),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="Only errors on stderr: no messages, no progress bars."),
    verbose: int = typer.Option(0, "-v", "--verbose", count=True, help="Show the log: -v INFO, -vv DEBUG (and tracebacks)."),
) -> None:
    """Point clouds of bridges to IFC 4.3 models."""
    if quiet and verbose:
        raise typer.BadParameter("give -q or -v, not both", param_hint="-q/-v")
    terminal.set_verbosity(-1 if quiet else verbose)


# --- info (io) -------------------------------------------------------------------------


@app.command("info")
def info_command(
    path: Path = typer.Argument(..., help="Point cloud file (.las .laz .e57 .ply .xyz .pts .txt)."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Count, bounds, attributes, spacing and points per class of a point cloud file."""
    import json

    from bridgetwin.io.info import cloud_info, info_tables

    with terminal.progress(f"{path.name}", {"read": "reading", "spacing": "spacing"}) as steps:
        info = cloud_info(path, progress=steps.update)
    if as_json:
        print(json.dumps(info.to_json(), indent=2))
        return
    out = Console()
    for table in info_tables(info):
        out.print(table)


@app.command("convert")
def convert_command(
    input_path: Path = typer.Argument(..., metavar="IN", help="Point cloud file (.las .laz .e57 .ply .xyz .pts .txt)."),
    output: Path = typer.Argument(..., metavar="OUT", help="File to write; its extension picks the format."),
    as_json: bool = _JSON,
) -> None:
    """Write a point cloud in another format, every attribute and the class table kept
    (e.g. labeled.laz -> labeled.ply for CloudCompare)."""
    from bridgetwin.io import read_cloud, write_cloud

    with terminal.progress(f"convert {input_path.name}"):
        cloud = read_cloud(input_path)
        written = write_cloud(cloud, output)
    _emit(as_json, {"input": input_path, "output": written, "points": len(cloud), "attributes": cloud.attributes()},
          _said, f"wrote {written}: {len(cloud):,} points ({', '.join(cloud.attributes()) or 'xyz only'})")


# --- prepare -----------------------------------------------------------------------------


def _parse_crop_box(text: str | None) -> tuple[float, ...] | None:
    from bridgetwin.core.errors import ParameterError

    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 6:
        raise ParameterError(
            f"--crop-box: expected 6 comma-separated numbers xmin,ymin,zmin,xmax,ymax,zmax, got {text!r}"
        )
    return values


@app.command("prepare")
def prepare_command(
    input_path: Path = typer.Argument(..., metavar="IN", help="Point cloud file (.las .laz .e57 .ply .xyz .pts .txt)."),
    output: Path = typer.Option(..., "-o", "--output", help="Prepared point cloud to write (.laz recommended)."),
    spacing: float = typer.Option(0.05, "--spacing", help="Voxel edge of the subsampling, metres."),
    crop_box: str | None = typer.Option(None, "--crop-box", help="Keep points in xmin,ymin,zmin,xmax,ymax,zmax (metres)."),
    crop_polygon: Path | None = typer.Option(
        None, "--crop-polygon", help="Keep points inside a plan polygon: CSV of x,y rows or GeoJSON."
    ),
    sor_k: int | None = typer.Option(None, "--sor-k", help="Neighbours of the statistical outlier test (0 = off)."),
    sor_std: float | None = typer.Option(None, "--sor-std", help="Statistical test cut: mean + S x std."),
    radius: float | None = typer.Option(None, "--radius", help="Radius of the radius outlier test, metres (default 4 x spacing)."),
    min_neighbours: int | None = typer.Option(
        None, "--min-neighbours", help="Radius test: fewer neighbours than this = outlier (0 = off)."
    ),
    stream: bool | None = typer.Option(
        None, "--stream/--no-stream", help="Process a LAS/LAZ file tile by tile (default: when it is too large for memory)."
    ),
    chunk_size: int | None = typer.Option(None, "--chunk-size", help="Points read per chunk when streaming."),
    tile_points: int | None = typer.Option(None, "--tile-points", help="Target points per tile when streaming."),
    as_json: bool = _JSON,
) -> None:
    """Crop, remove outliers and voxel-subsample a point cloud (streams large LAS/LAZ)."""
    from bridgetwin.prepare import PrepareConfig, prepare_file, read_polygon

    options = {
        "spacing": spacing,
        "crop_box": _parse_crop_box(crop_box),
        "crop_polygon": read_polygon(crop_polygon) if crop_polygon is not None else None,
        "sor_k": sor_k,
        "sor_std_ratio": sor_std,
        "ror_radius": radius,
        "ror_min_neighbours": min_neighbours,
        "chunk_size": chunk_size,
        "tile_points": tile_points,
    }
    config = PrepareConfig(**{k: v for k, v in options.items() if v is not None or k in ("crop_box", "crop_polygon")})
    labels = {"read": "reading", "score": "scoring", "write": "writing"}
    with terminal.progress(f"prepare {input_path.name}", labels) as steps:
        done = prepare_file(input_path, output, config, progress=steps.update, stream=stream)
    how = f"streamed in {done.tiles} tiles" if done.streamed else "in memory"
    _emit(as_json, done, _said,
           f"wrote {done.out_path}: {done.points_out:,} points of {done.points_in:,} "
           f"({how}; {done.points_cropped:,} after crop, {done.points_subsampled:,} after "
           f"{config.spacing:g} m voxels, {done.points_subsampled - done.points_out:,} outliers removed)")


# --- synth -------------------------------------------------------------------------------


@app.command("synth")
def synth_command(
    preset_name: str = typer.Argument(..., metavar="PRESET", help="Bridge preset: demo, curved-350, skewed (box girders); beam-slab, box-2cell, slab-wall, composite-curved, box-column; random (drawn from the family with --seed)."),
    output: Path = typer.Option(..., "-o", "--output", help="Folder to write scan, truth and templates to."),
    overrides: list[str] = typer.Option([], "--set", help="Override a bridge parameter, key=value (repeatable)."),
    seed: int = typer.Option(0, "--seed", help="Seed of terrain, vegetation and scan noise."),
    spacing: float | None = typer.Option(None, "--spacing", help="Scan point spacing, metres (default 0.05)."),
    incomplete: float | None = typer.Option(None, "--incomplete", help="Share of chosen elements' points removed, 0..1."),
    incomplete_classes: str | None = typer.Option(
        None, "--incomplete-classes", help="Comma-separated classes that lose parts, e.g. pier,bearing."
    ),
    pixel_size: float = typer.Option(0.10, "--pixel-size", help="Template pixel size, metres."),
    no_scan: bool = typer.Option(False, "--no-scan", help="Write truth and templates only."),
    as_json: bool = _JSON,
) -> None:
    """Make a synthetic bridge: simulated scan with ground truth, truth meshes, templates."""
    from bridgetwin.synth.output import write_synth
    from bridgetwin.synth.run import synthesize

    scan_options: dict = {}
    if spacing is not None:
        scan_options["spacing"] = spacing
    if incomplete is not None:
        scan_options["incomplete"] = incomplete
    if incomplete_classes is not None:
        scan_options["incomplete_classes"] = incomplete_classes
    with terminal.progress(f"synth {preset_name}: building and scanning" if not no_scan else f"synth {preset_name}"):
        made = synthesize(preset_name, overrides, scan_options, seed, pixel_size, scan=not no_scan)
        bridge, cloud, templates, params = made.bridge, made.cloud, made.templates, made.bridge.params
        written = write_synth(bridge, output, cloud, templates)
    parts = ", ".join(f"{n} {name}" for name, n in written.counts.items())
    lines = [f"{params.name}: {params.length:.1f} m, {params.spans} spans, radius {params.radius:g} m, {params.crs}"]
    if written.scan is not None:
        lines.append(f"wrote {written.scan}: {written.points:,} points")
    lines.append(f"wrote {output / 'truth'}: {written.meshes} element meshes ({parts}), ground, axis.csv, truth.json")
    lines.append(f"wrote {output / 'templates'}: {written.templates} templates")
    summary = {"bridge": params.name, "length": params.length, "spans": params.spans, "radius": params.radius,
               "crs": params.crs, "scan": written.scan, "points": written.points, "truth": output / "truth",
               "meshes": written.meshes, "elements": dict(written.counts), "templates": written.templates}
    _emit(as_json, summary, _said, *lines)


# --- segment, review, template, evaluate segmentation -----------------------------------


def _review_prompt(item: dict) -> str:
    from rich.prompt import Prompt

    asker = Console(stderr=True)  # a question is shown even with -q
    asker.print(
        f"[bold]{item['template']}[/] ({item['class']}) in {item['view']} section {item['section']} "
        f"at station {item['station']:.2f} m, score {item['score']:.3f}, bbox {item['bbox']}; "
        f"thumbnail {item['thumbnail']}"
    )
    return Prompt.ask("accept, reject or quit", choices=["a", "r", "q"], console=asker)


def _review_and_relabel(out: Path) -> dict:
    from bridgetwin.segment.folder import SegmentOutput
    from bridgetwin.segment.review import run_review
    from bridgetwin.segment.workflow import relabel

    output = SegmentOutput(out)
    decided, left = run_review(out, _review_prompt)
    console.print(f"{decided} decision(s) recorded in {output.review}, {left} still pending")
    if decided:
        relabel(out)
        console.print(f"re-labeled {output.labeled} with the decisions")
    return {"decided": decided, "pending": left, "relabeled": bool(decided)}


@app.command("segment")
def segment_command(
    cloud: Path = typer.Argument(..., help="Point cloud (.las/.laz/.e57/.ply/.xyz/.pts)."),
    templates: Path = typer.Option(..., "--templates", help="Folder of templates (PNG + JSON sidecar)."),
    output: Path = typer.Option(..., "-o", "--output", help="Output folder."),
    axis: Path | None = typer.Option(None, "--axis", help="Axis as CSV (x,y,z) or IFC (IfcAlignment); default: estimated."),
    uncertain: str | None = typer.Option(
        None, "--uncertain", help="Uncertain matches: accept (the default), reject or ask; sets match.uncertain."
    ),
    t1: float | None = typer.Option(None, "--t1", help="Scores above t1 are accepted; sets match.t1."),
    t2: float | None = typer.Option(
        None, "--t2", help="Scores below t2 are rejected, between t2 and t1 uncertain; sets match.t2."
    ),
    thickness: float | None = typer.Option(
        None, "--thickness", help="Section thickness, metres (default: automatic); sets section.thickness."
    ),
    pixel_size: float | None = typer.Option(None, "--pixel-size", help="Section pixel size, metres; sets section.pixel_size."),
    search: bool | None = typer.Option(
        None, "--search/--no-search", help="Rotation (+-15 deg) / scale (+-20 %) search; sets match.search."
    ),
    settings: list[str] = typer.Option(
        [], "--set", help="Set an option, group.key=value (repeatable), e.g. match.t1=0.8 or split.foot_reach=none; "
        "groups section, match, claim, split, ground, instance (bridgetwin.segment.config; defaults there).",
    ),
    as_json: bool = _JSON,
) -> None:
    """Label a point cloud by template matching in its cross-sections."""
    from bridgetwin.core.config import override_config, parse_assignments
    from bridgetwin.segment.config import SegmentConfig
    from bridgetwin.segment.workflow import segment_files

    given = {"match.uncertain": uncertain, "match.t1": t1, "match.t2": t2, "section.thickness": thickness,
             "section.pixel_size": pixel_size, "match.search": search}
    table = {**parse_assignments(settings, "--set"), **{k: v for k, v in given.items() if v is not None}}
    config = override_config(SegmentConfig(), table, "segment")
    with terminal.progress(f"segment {cloud.name}"):
        result = segment_files(cloud, templates, output, axis, config)
    kept = int(result.kept.sum())
    sections = len(result.slicings["cross"].images) if "cross" in result.slicings else 0
    skew = list(result.skew.degrees)
    summary = {"sections": sections, "skew_deg": skew, "template_searches": result.operations,
               "matches": len(result.matches), "kept": kept, "uncertain": len(result.uncertain()), "output": output}
    turned = f" (turned {skew[0]:g} and {skew[1]:g} degrees at the ends)" if any(skew) else ""
    line = (f"{sections} sections{turned}, {result.operations} template searches, {len(result.matches)} matches of "
            f"which {kept} kept, {len(result.uncertain())} uncertain; wrote {output}")
    if not as_json:
        _said(line)
    if config.match.uncertain == "ask" and result.uncertain():
        summary["review"] = _review_and_relabel(output)
    if as_json:
        _emit(as_json, summary, _said)


@app.command("review")
def review_command(
    output: Path = typer.Argument(..., metavar="OUT", help="Output folder of `bridgetwin segment`."),
    as_json: bool = _JSON,
) -> None:
    """Accept or reject uncertain matches; decisions are saved one by one, then re-labels."""
    _emit(as_json, _review_and_relabel(output), _said)


@template_app.command("cut")
def template_cut_command(
    image: Path = typer.Argument(..., help="Section image (PNG), e.g. OUT/sections/cross_0012.png or longitudinal_0001.png (its view and offset are read from index.json beside it)."),
    rect: str = typer.Option(..., "--rect", help="Window col,row,width,height in pixels."),
    class_name: str = typer.Option(..., "--class", help="Element class of the template."),
    output: Path = typer.Option(..., "-o", "--output", help="Templates folder."),
    mask: Path | None = typer.Option(None, "--mask", help="Image whose non-zero pixels are the element."),
    colour: str | None = typer.Option(None, "--colour", help="R,G,B of the element painted into IMAGE."),
    name: str | None = typer.Option(None, "--name", help="Template name (default: the class)."),
    pixel_size: float | None = typer.Option(None, "--pixel-size", help="Metres per pixel (default: from sections/index.json, else 0.10)."),
    expected_count: int | None = typer.Option(None, "--expected-count", help="Times it appears per section."),
    as_json: bool = _JSON,
) -> None:
    """Cut a template from a section image and a rectangle."""
    import cv2

    from bridgetwin.core.errors import ParameterError, TemplateError
    from bridgetwin.core.names import check_name
    from bridgetwin.io.templates import write_template
    from bridgetwin.segment.folder import SECTION_INDEX, read_section_index
    from bridgetwin.segment.templates import cut_template

    def load(path: Path):
        if not path.is_file():
            raise TemplateError(f"{path}: image not found; check the path")
        picture = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if picture is None:
            raise TemplateError(f"{path}: not a readable image")
        return picture

    try:
        box = tuple(int(v) for v in rect.split(","))
        rgb = None if colour is None else tuple(int(v) for v in colour.split(","))
    except ValueError:
        raise ParameterError("template cut: --rect needs col,row,width,height and --colour R,G,B integers") from None
    if len(box) != 4 or (rgb is not None and len(rgb) != 3):
        raise ParameterError("template cut: --rect needs 4 integers, --colour 3")
    check_name(class_name, "template cut: --class")
    check_name(name or class_name, "template cut: --name")
    origin, size, view, offset = None, pixel_size, "cross", None
    if (image.parent / SECTION_INDEX).is_file():
        for entry in read_section_index(image.parent):
            if entry["file"] == image.name:
                origin, size = (entry["t0"], entry["h0"]), entry["pixel_size"] if size is None else size
                view, offset = entry.get("view", "cross"), entry.get("station")
    template = cut_template(
        load(image), box, class_name, 0.10 if size is None else size, name or class_name,
        mask_image=None if mask is None else load(mask), colour=rgb, origin=origin,
        expected_count=expected_count, view=view, offset=offset,
    )
    written = write_template(template, output, overwrite=False)
    _emit(as_json, {"template": template.name, "written": written}, _said, f"wrote {written}")


@template_app.command("derive")
def template_derive_command(
    labeled: list[Path] = typer.Argument(..., help="Labeled point cloud(s); each is used where it labels a station."),
    stations: list[float] = typer.Option(..., "--station", help="Station of a labeled cross-section, metres (repeatable)."),
    output: Path = typer.Option(..., "-o", "--output", help="Templates folder (existing templates are never overwritten)."),
    axis: Path | None = typer.Option(None, "--axis", help="Axis CSV/IFC (default: axis.csv beside the first cloud, else estimated)."),
    thickness: float = typer.Option(1.0, "--thickness", help="Slice thickness, metres."),
    skew: str | None = typer.Option(
        None, "--skew", help="START,END angles of the sections at the axis ends, degrees, as segment's "
                             "section.skew_deg (default: estimated from the cloud, as segment does)."),
    as_json: bool = _JSON,
) -> None:
    """Make a template for every element labeled at each station, uniquely named."""
    from bridgetwin.core.config import override_config
    from bridgetwin.segment.templates import DeriveConfig
    from bridgetwin.segment.workflow import derive_files

    table = {"thickness": thickness} if skew is None else {"thickness": thickness, "skew_deg": skew}
    config = override_config(DeriveConfig(), table, "template derive")
    with terminal.progress("deriving templates"):
        written = derive_files(labeled, stations, output, axis, config)
    _emit(as_json, {"folder": output, "templates": [t.name for t in written]}, _said,
           f"wrote {len(written)} templates to {output}: {', '.join(t.name for t in written)}")


@evaluate_app.command("segmentation")
def evaluate_segmentation_command(
    labeled: Path = typer.Argument(..., help="labeled.laz written by `bridgetwin segment`."),
    truth: Path = typer.Option(..., "--truth", help="The same cloud with true class and instance."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of the table."),
) -> None:
    """Table 1 (matching success), per-class IoU, mIoU and instances against the truth."""
    import json

    from bridgetwin.evaluate.segmentation import evaluate_files, format_report

    with terminal.progress(f"evaluate {labeled.name}"):
        report = evaluate_files(labeled, truth)
    if as_json:
        print(json.dumps(report.to_dict(), indent=1))
    else:
        print(format_report(report))


# --- mesh, evaluate mesh ----------------------------------------------------------------


@app.command("mesh")
def mesh_command(
    labeled: Path = typer.Argument(..., help="Labeled point cloud (LAS/LAZ with class and instance)."),
    output: Path = typer.Option(..., "-o", "--output", help="Folder for one PLY per instance and meshes.json."),
    method: str = typer.Option("auto", "--method", help="partition | sweep | auto | alpha | bpa | poisson"),
    axis: Path = typer.Option(None, "--axis", help="Axis CSV (x,y,z); needed by the sweep and curved elements."),
    templates: Path = typer.Option(None, "--templates", help="Template folder; masks give the sweep profiles."),
    cells: str = typer.Option(
        None, "--cells", help="Override the partition: cells along,cross,cross (e.g. 20,2,1); sets partition.cells."
    ),
    overlap: float = typer.Option(None, "--overlap", help="Override the partition overlap, metres; sets partition.overlap."),
    no_simplify: bool = typer.Option(
        False, "--no-simplify", help="Keep the meshes unsimplified; sets simplify.simplify_tolerance=0."
    ),
    settings: list[str] = typer.Option(
        [], "--set", help="Set an option, group.key=value (repeatable), e.g. partition.max_cells_along=200; groups "
        "clean, partition, sweep, design, across, circle, fit, simplify, baseline (bridgetwin.mesh.config; defaults there).",
    ),
    allow_partial: bool = typer.Option(
        False, "--allow-partial", help="Exit 0 when some instances fail (default: exit 3; none made: exit 2)."
    ),
    instances: Path = typer.Option(
        None, "--instances",
        help="The segment's instances.json (or its folder): the template of each instance. "
             "Default: the one beside LABELED.",
    ),
    as_json: bool = _JSON,
) -> None:
    """One closed mesh per labeled element instance (partition-based or profile sweep)."""
    from bridgetwin.core.config import override_config, parse_assignments
    from bridgetwin.mesh.config import MeshConfig
    from bridgetwin.mesh.workflow import mesh_files

    given = {"partition.cells": cells, "partition.overlap": overlap,
             "simplify.simplify_tolerance": 0.0 if no_simplify else None}
    table = {**parse_assignments(settings, "--set"), **{k: v for k, v in given.items() if v is not None}}
    config = override_config(MeshConfig(), table, "mesh")
    with terminal.progress(f"mesh {labeled.name}") as steps:
        def progress(name: str) -> None:
            steps.advance(f"mesh {name}")
            if terminal.verbosity > 0 or not terminal.shows_progress:
                terminal.say(f"mesh {name}")

        results = mesh_files(labeled, output, method, axis, templates, config, progress=progress,
                             allow_partial=allow_partial, instances=instances)
    failed = [r for r in results if not r.ok]
    rows = [{"name": r.name, "class": r.class_name, "instance": r.instance, "method": r.method, "ok": r.ok,
             "points": r.points, "seconds": r.seconds, "error": r.error,
             "warnings": list(r.warnings)} for r in results]
    _emit(as_json, {"output": output, "meshed": len(results) - len(failed), "instances": rows}, _said,
           f"{len(results) - len(failed)} of {len(results)} instances meshed into {output}",
           *(f"  {result.name}: failed: {result.error}" for result in failed),
           *(f"  warning: {line}" for result in results for line in result.warnings))


@evaluate_app.command("mesh")
def evaluate_mesh_command(
    meshes: Path = typer.Argument(..., help="Folder written by `bridgetwin mesh`."),
    points: Path = typer.Option(..., "--points", help="The labeled point cloud the meshes were made from."),
    truth: Path = typer.Option(None, "--truth", help="Folder of true meshes <class>_<instance>.ply."),
    as_json: bool = typer.Option(False, "--json", help="Print a JSON list instead of a table."),
) -> None:
    """Deviation of the points from their meshes, closure, volumes, triangles and time."""
    import json

    from rich.table import Table

    from bridgetwin.core.errors import InputFileError
    from bridgetwin.evaluate.mesh import evaluate_folder
    from bridgetwin.io.registry import read_cloud

    from bridgetwin.mesh.folder import read_index

    if truth is not None and not truth.is_dir():
        raise InputFileError(f"{truth}: truth folder not found")
    read_index(meshes)  # fail before the (long) read of the points
    with terminal.progress(f"evaluate {meshes.name}"):
        rows = evaluate_folder(meshes, read_cloud(points), truth)
    if as_json:
        print(json.dumps([row.to_dict() for row in rows], indent=2))
        return
    table = Table(title=f"meshes in {meshes}")
    for column in ("instance", "method", "watertight", "mean dev cm", "p95 dev cm", "to truth cm",
                   "volume m3", "true m3", "triangles", "seconds", "error"):
        table.add_column(column)

    def cm(value):
        return "" if value is None else f"{100 * value:.2f}"

    def num(value, digits=3):
        return "" if value is None else f"{value:.{digits}f}"

    for row in rows:
        table.add_row(f"{row.class_name}_{row.instance}", row.method, "yes" if row.watertight else "no",
                      cm(row.mean_deviation), cm(row.p95_deviation), cm(row.truth_mean), num(row.volume),
                      num(row.true_volume), str(row.triangles), num(row.seconds, 2), row.error or "")
    Console(width=220).print(table)


# --- build, run ---------------------------------------------------------------------------


@app.command("build")
def build_command(
    labeled: Path = typer.Argument(..., help="Labeled point cloud (its CRS; linked as the source)."),
    meshes: Path = typer.Argument(..., help="Folder of element meshes (<class>_<instance>.ply)."),
    output: Path = typer.Option(Path("bridge.ifc"), "-o", "--output", help="IFC file to write."),
    as_json: bool = _JSON,
    ontology: Path | None = typer.Option(None, "--ontology", help="Turtle ontology (default: built-in)."),
    epsg: str | None = typer.Option(None, "--epsg", help="Project CRS, e.g. 2056 (default: the cloud's)."),
    name: str = typer.Option("bridgetwin", "--name", help="Project name; seeds the stable GlobalIds."),
    report: str | None = typer.Option(None, "--report", help="Report file to link as a document."),
    axis: Path | None = typer.Option(
        None, "--axis", help="Axis CSV/IFC for the IfcAlignment (default: axis.csv beside the labeled cloud)."
    ),
    no_alignment: bool = typer.Option(False, "--no-alignment", help="No IfcAlignment: place elements locally."),
    language: str = typer.Option("en", "--language", help="Language of the names: en, de, fr or it."),
    author: str | None = typer.Option(None, "--author", help="Author written in the file header."),
    organisation: str | None = typer.Option(None, "--organisation", help="Organisation written in the file header."),
) -> None:
    """Build the IFC 4.3 bridge model from element meshes and the ontology."""
    from bridgetwin.model import ModelSettings, build_ifc_file

    settings = ModelSettings(
        project_name=name, report=report, language=language, author=author, organisation=organisation
    )
    with terminal.progress(f"build {output.name}"):
        result = build_ifc_file(
            labeled, meshes, output, ontology, settings, epsg=epsg, axis=axis, alignment=not no_alignment
        )
    total = sum(result.counts.values())
    parts = ", ".join(f"{count} {key}" for key, count in sorted(result.counts.items()))
    frame = f"EPSG:{result.epsg}" if result.epsg is not None else "local frame"
    along = ""
    if result.alignment is not None:
        horizontal, vertical, plan, height = result.alignment
        along = f", IfcAlignment of {horizontal} + {vertical} segments (within {plan:.2f} m / {height:.2f} m)"
    _emit(as_json, {"ifc": result.path, "elements": total, "counts": dict(result.counts), "epsg": result.epsg,
                    "alignment": result.alignment, "notes": list(result.notes)},
          _said, f"wrote {result.path}: {total} elements ({parts}), {frame}{along}")
    if not as_json:
        for note in result.notes:
            console.print(note, soft_wrap=True, markup=False)


@app.command("run")
def run_command(
    project_file: Path = typer.Argument(..., metavar="PROJECT", help="project.toml naming inputs, options and outputs."),
    force: bool = typer.Option(False, "--force", help="Rerun every stage even if its inputs did not change."),
    allow_outside: bool = typer.Option(
        False, "--allow-outside", help="Let the project's paths (output, templates, ...) lie outside its folder."
    ),
    as_json: bool = _JSON,
) -> None:
    """Run prepare -> segment -> mesh -> build; only the stages whose inputs changed."""
    from bridgetwin.pipeline import load_project, run_project

    project = load_project(project_file, allow_outside)
    with terminal.progress(f"run {project_file.name}") as steps:
        result = run_project(project, steps.note, force=force)
    _report_run(as_json, result)


def _report_run(as_json: bool, result) -> None:
    summary = {"ifc": result.project.ifc, "report": result.project.report, "ran": list(result.ran),
               "reused": list(result.reused), "stages": result.summaries}
    _emit(as_json, summary, _said, f"IFC model: {result.project.ifc}", f"report:    {result.project.report}")


# --- demo ---------------------------------------------------------------------------------


@app.command("demo")
def demo_command(
    output: Path = typer.Option(Path("bridgetwin-demo"), "-o", "--output", help="Folder for the demo data and results."),
    as_json: bool = _JSON,
) -> None:
    """Everything on a built-in synthetic bridge: synth, prepare, segment, mesh, build, report."""
    from bridgetwin.pipeline import run_demo

    with terminal.progress("demo") as steps:
        result = run_demo(output, steps.note)
    _report_run(as_json, result)


# --- export and structural analysis -------------------------------------------------------

export_app = typer.Typer(no_args_is_help=True, help="Export the model for other software.")
app.add_typer(export_app, name="export")


@export_app.command("ifc4")
def export_ifc4_command(
    source: Path = typer.Argument(..., help="IFC 4.3 bridge model (bridge.ifc of `bridgetwin build`)."),
    output: Path = typer.Option(..., "-o", "--output", help="IFC4 file to write, e.g. bridge-ifc4.ifc."),
    analytical: bool = typer.Option(True, "--analytical/--no-analytical", help="Add the analytical model (Structural Analysis View)."),
    as_json: bool = _JSON,
) -> None:
    """IFC 4.3 -> IFC4 (IfcBridge -> IfcBuilding, IfcBridgePart -> IfcBuildingStorey ...), with the analytical model."""
    from bridgetwin.model.ifc4 import export_ifc4_file

    with terminal.progress(f"export {source.name}"):
        path, summary, built = export_ifc4_file(source, output, analytical)
    changed = ", ".join(f"{key} ({n})" for key, n in summary.reassigned.items()) or "no class changed"
    lines = [f"IFC4 model: {path}", f"classes: {changed}"]
    data = {"ifc4": path, "reassigned": dict(summary.reassigned), "analytical": None}
    if built is not None:
        members = sum(m.kind != "bearing" for m in built.members)
        connections = len(built.nodes) - len(built.bearings)
        lines.append(f"analytical model: {members} curve members, {connections} point connections")
        data["analytical"] = {"curve_members": members, "point_connections": connections}
    _emit(as_json, data, _said, *lines)


@app.command("analyse")
def analyse_command(
    project: Path = typer.Argument(..., help="project.toml, a folder holding one (bridgetwin-demo), a project output folder or bridge.ifc."),
    as_json: bool = _JSON,
) -> None:
    """Derive the analytical model, compute dead load and EN 1991-2 LM1 traffic, write results and plots."""
    from bridgetwin.structural.workflow import analyse_project

    with terminal.progress(f"analyse {project.name}") as steps:
        result = analyse_project(project, say=steps.note)
    summary = result.summary
    if as_json:
        outputs = {"summary": result.output.summary, "report": result.output.report,
                   "ifc": result.output.ifc, "ifc4": result.output.ifc4}
        _emit(True, {**summary, "outputs": outputs}, _said)
        return
    for note in summary["model"]["notes"]:
        console.print(f"note: {note}")
    for span in summary["spans"]:
        console.print(
            f"span {span['span']}: {span['length']:.2f} m, mid-span moment G {span['moment_DL'] / 1e6:.2f} MN m "
            f"(hand {span['hand_moment_DL'] / 1e6:.2f}), G+LM1 {(span['moment_DL_LM1'] or 0) / 1e6:.2f} MN m"
        )
    console.print(
        f"reactions vs load: largest relative error {summary['max_relative_error']:.1e}; "
        f"IFC to results {summary['timings']['ifc_to_results']:.1f} s\n"
        f"results: {result.output.summary}\nreport:  {result.output.report}\nIFC:     {result.output.ifc}, {result.output.ifc4}"
    )


# --- defects, serve -----------------------------------------------------------------------

defects_app = typer.Typer(no_args_is_help=True, help="Inspection database: defects, documents, IFC, BCF.")
app.add_typer(defects_app, name="defects")
_PROJECT = typer.Option(Path("."), "--project", "-p", help="Project folder (holds defects.sqlite and documents/).")
_DB = typer.Option(None, "--db", help="Database URL (postgresql://user@host/db); default: PROJECT/defects.sqlite.")
_USER = typer.Option(None, "--user", help="Who the change is recorded as (default: $BRIDGETWIN_USER or login).")


def _when(text: str | None, end: bool = False):
    """An ISO date or date-time (UTC); a bare date as an upper bound means its whole day."""
    from bridgetwin.defects.dates import parse_when

    return parse_when(text, end)


def _triple(text: str | None, name: str):
    from bridgetwin.core.errors import ParameterError

    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise ParameterError(f"{name}: give three numbers x,y,z, got {text!r}")
    return values


@defects_app.command("init")
def defects_init_command(
    ifc: Path | None = typer.Option(None, "--ifc", help="IFC model whose elements defects are placed on."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Create or migrate the database and record the bridge and elements of a model."""
    from bridgetwin.defects import DefectProject

    with DefectProject(project, db, user, create=True) as defects:
        name, count = defects.init(ifc)
        url = defects.database.safe_url
    _emit(as_json, {"database": url, "bridge": name if ifc else None, "elements": count if ifc else None}, _said,
           f"database {url} ready" + (f"; {name}: {count} elements" if ifc else ""))


@defects_app.command("inspection")
def defects_inspection_command(
    date: str = typer.Option(..., "--date", help="Day of the inspection, YYYY-MM-DD."),
    inspector: str = typer.Option(..., "--inspector", help="Who inspected."),
    kind: str = typer.Option("routine", "--kind", help="routine, principal or special."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Record an inspection; prints its id (give it to `add --inspection`)."""
    from bridgetwin.defects import DefectProject

    day = _when(date)
    with DefectProject(project, db, user) as defects:
        made = defects.add_inspection(day.date(), inspector, kind)
    _emit(as_json, {"inspection": made}, print, str(made))


@defects_app.command("add")
def defects_add_command(
    element: str = typer.Option(..., "--element", help="IFC GlobalId of the element."),
    defect_type: str = typer.Option(..., "--type", help="Defect type from the catalogue (crack, spalling, ...)."),
    at: str = typer.Option(..., "--at", help="Position x,y,z, metres, project CRS."),
    radius: float = typer.Option(..., "--radius", help="Radius of influence, metres."),
    severity: str | None = typer.Option(None, "--severity", help="low, medium or high."),
    grade: int | None = typer.Option(None, "--grade", help="KUBA condition grade 1-5."),
    normal: str | None = typer.Option(None, "--normal", help="Surface normal nx,ny,nz (default: from the surface)."),
    crack_width: float | None = typer.Option(None, "--crack-width", help="Crack width, mm."),
    crack_length: float | None = typer.Option(None, "--crack-length", help="Crack length, m."),
    status: str = typer.Option("open", "--status", help="open, monitored or repaired."),
    notes: str = typer.Option("", "--notes", help="Free text."),
    inspection: int | None = typer.Option(None, "--inspection", help="Id of the inspection that found it."),
    ifc: Path | None = typer.Option(None, "--ifc", help="Model to check the position on (default: the one of init)."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Add one defect; prints its GUID."""
    from bridgetwin.defects import DefectInput, DefectProject

    item = DefectInput(element=element, type=defect_type, position=_triple(at, "--at"), radius=radius,
                       severity=severity, grade=grade, normal=_triple(normal, "--normal"), crack_width=crack_width,
                       crack_length=crack_length, status=status, notes=notes, inspection=inspection)
    with DefectProject(project, db, user) as defects:
        added = defects.add(item, ifc)
    _emit(as_json, added, print, added["guid"])


@defects_app.command("import")
def defects_import_command(
    path: Path = typer.Argument(..., metavar="FILE", help="Defects as CSV or JSON (docs/defects.md)."),
    ifc: Path | None = typer.Option(None, "--ifc", help="Model to check positions on (default: the one of init)."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Add every defect of a file, all or none."""
    from bridgetwin.defects import DefectProject

    with DefectProject(project, db, user) as defects:
        imported = defects.import_file(path, ifc)
    _emit(as_json, {"file": path, "imported": imported}, _said, f"imported {len(imported)} defects from {path}")


@defects_app.command("edit")
def defects_edit_command(
    guid: str = typer.Argument(..., help="Defect GUID."),
    version: int = typer.Option(..., "--version", help="The version you edited (from `defects list`)."),
    status: str | None = typer.Option(None, "--status"), severity: str | None = typer.Option(None, "--severity"),
    grade: int | None = typer.Option(None, "--grade"), notes: str | None = typer.Option(None, "--notes"),
    radius: float | None = typer.Option(None, "--radius"),
    crack_width: float | None = typer.Option(None, "--crack-width"), crack_length: float | None = typer.Option(None, "--crack-length"),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Change a defect; refused if it changed since --version."""
    from bridgetwin.defects import DefectProject

    given = dict(status=status, severity=severity, grade=grade, notes=notes, radius=radius,
                 crack_width=crack_width, crack_length=crack_length)
    with DefectProject(project, db, user) as defects:
        result = defects.edit(guid, version, {k: v for k, v in given.items() if v is not None})
    _emit(as_json, result, _said, f"defect {guid} now at version {result['version']}")


@defects_app.command("attach")
def defects_attach_command(
    guid: str = typer.Argument(..., help="Defect GUID."),
    path: Path = typer.Argument(..., metavar="FILE", help="File to attach."),
    document_type: str = typer.Option(..., "--type", help="photo, report, drawing or measurement."),
    title: str | None = typer.Option(None, "--title", help="Title (default: the file name)."),
    document: str | None = typer.Option(None, "--document", help="Add the file as a new version of this document GUID."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Attach a document to a defect (content-addressed under PROJECT/documents)."""
    from bridgetwin.defects import DefectProject

    with DefectProject(project, db, user) as defects:
        result = defects.attach(guid, path, document_type, title, document)
    _emit(as_json, result, print, f"{result['guid']} version {result['version']}")


@defects_app.command("list")
def defects_list_command(
    defect_type: str | None = typer.Option(None, "--type"), severity: str | None = typer.Option(None, "--severity"),
    element: str | None = typer.Option(None, "--element", help="IFC GlobalId."), status: str | None = typer.Option(None, "--status"),
    created_from: str | None = typer.Option(None, "--created-from"), created_to: str | None = typer.Option(None, "--created-to"),
    modified_from: str | None = typer.Option(None, "--modified-from"), modified_to: str | None = typer.Option(None, "--modified-to"),
    version: int | None = typer.Option(None, "--version"),
    at: str | None = typer.Option(None, "--at", help="The state at this date/time, read back from the audit log."),
    at_inspection: int | None = typer.Option(None, "--at-inspection", help="The state at the date of this inspection."),
    as_json: bool = typer.Option(False, "--json"), project: Path = _PROJECT, db: str | None = _DB,
) -> None:
    """List defects, filtered."""
    import json

    from rich.table import Table

    from bridgetwin.defects import DefectFilter, DefectProject

    where = DefectFilter(defect_type, severity, element, status, _when(created_from), _when(created_to, True),
                         _when(modified_from), _when(modified_to, True), version)
    with DefectProject(project, db) as defects:
        when = defects.inspection_end(at_inspection) if at_inspection is not None else _when(at, True)
        rows = defects.list(where, when)
    if as_json:
        print(json.dumps(rows, indent=2, ensure_ascii=False))
        return
    table = Table(title=f"{len(rows)} defects")
    for column in ("guid", "element", "type", "severity", "grade", "status", "radius m", "modified", "version"):
        table.add_column(column)
    for row in rows:
        table.add_row(row["guid"], row["element"], row["type"], row["severity"], str(row["grade"]), row["status"],
                      f"{row['radius']:.2f}", row["modified"][:19], str(row["version"]))
    Console(width=200).print(table)


@defects_app.command("history")
def defects_history_command(
    guid: str = typer.Argument(..., help="GUID of a defect or document."),
    as_json: bool = typer.Option(False, "--json"), project: Path = _PROJECT, db: str | None = _DB,
) -> None:
    """Every recorded change of a defect or document: who, when, what."""
    import json

    from bridgetwin.defects import DefectProject

    with DefectProject(project, db) as defects:
        rows = defects.history(guid)
    if as_json:
        print(json.dumps(rows, indent=2, ensure_ascii=False))
        return
    for row in rows:
        print(f"{row['at'][:19]}  {row['who']:<12} {row['action']:<7} {json.dumps(row['data'], ensure_ascii=False)}")


@defects_app.command("docs")
def defects_docs_command(
    guid: str = typer.Argument(..., help="Defect GUID."),
    document_type: str | None = typer.Option(None, "--type", help="photo, report, drawing or measurement."),
    created_from: str | None = typer.Option(None, "--created-from"), created_to: str | None = typer.Option(None, "--created-to"),
    modified_from: str | None = typer.Option(None, "--modified-from"), modified_to: str | None = typer.Option(None, "--modified-to"),
    version: int | None = typer.Option(None, "--version", help="Documents that have at least this many versions."),
    as_json: bool = typer.Option(False, "--json"), project: Path = _PROJECT, db: str | None = _DB,
) -> None:
    """List the documents of a defect, filtered."""
    import json

    from rich.table import Table

    from bridgetwin.defects import DefectProject, DocumentFilter

    where = DocumentFilter(document_type, _when(created_from), _when(created_to, True), _when(modified_from),
                           _when(modified_to, True), version)
    with DefectProject(project, db) as defects:
        rows = defects.docs(guid, where)
    if as_json:
        print(json.dumps(rows, indent=2, ensure_ascii=False))
        return
    table = Table(title=f"{len(rows)} documents of {guid}")
    for column in ("guid", "type", "title", "version", "created", "modified", "file"):
        table.add_column(column)
    for row in rows:
        newest = row["versions"][-1]
        table.add_row(row["guid"], row["type"], row["title"], str(row["version"]), row["created"][:19],
                      row["modified"][:19], f"documents/{newest['sha256'][:2]}/{newest['sha256']}")
    Console(width=200).print(table)


@defects_app.command("apply")
def defects_apply_command(
    ifc: Path = typer.Argument(..., help="IFC model (bridge.ifc, or an earlier output to update in place)."),
    output: Path = typer.Option(..., "-o", "--output", help="IFC file to write (bridge-inspected.ifc)."),
    project: Path = _PROJECT, db: str | None = _DB, as_json: bool = _JSON,
) -> None:
    """Write every defect into the model: IfcSurfaceFeature / IfcVoidingFeature with documents."""
    from bridgetwin.defects import DefectProject

    with DefectProject(project, db) as defects, terminal.progress(f"apply defects to {ifc.name}"):
        result = defects.apply(ifc, output)
    data = {"ifc": output, "added": result.created, "updated": result.updated, "removed": result.removed,
            "documents": result.documents}
    _emit(as_json, data, _said, f"wrote {output}: {result.created} defects added, {result.updated} updated, "
                                 f"{result.removed} removed, {result.documents} documents linked")


@defects_app.command("bcf-export")
def defects_bcf_export_command(
    output: Path = typer.Argument(..., help="BCF file to write (.bcf)."),
    version: str = typer.Option("2.1", "--version", help="BCF version: 2.1 or 3.0."),
    defect_type: str | None = typer.Option(None, "--type"), severity: str | None = typer.Option(None, "--severity"),
    status: str | None = typer.Option(None, "--status"),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Write defects as BCF topics (one per defect, a viewpoint on it)."""
    from bridgetwin.defects import DefectFilter, DefectProject

    with DefectProject(project, db, user) as defects:
        count = defects.export_bcf(output, version, DefectFilter(type=defect_type, severity=severity, status=status))
    _emit(as_json, {"bcf": output, "topics": count, "version": version}, _said,
           f"wrote {output}: {count} topics (BCF {version})")


@defects_app.command("bcf-import")
def defects_bcf_import_command(
    path: Path = typer.Argument(..., metavar="FILE", help="BCF 2.1 or 3.0 file."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Read BCF topics: update known defects, add new ones where their viewpoint looks."""
    from bridgetwin.defects import DefectProject

    with DefectProject(project, db, user) as defects:
        added, updated = defects.import_bcf(path)
    _emit(as_json, {"bcf": path, "added": added, "updated": updated}, _said,
           f"{path}: {added} defects added, {updated} updated")


@defects_app.command("user")
def defects_user_command(
    name: str = typer.Argument(..., help="User name."),
    role: str = typer.Option(..., "--role", help="inspector, planner or manager."),
    project: Path = _PROJECT, db: str | None = _DB, user: str | None = _USER, as_json: bool = _JSON,
) -> None:
    """Create a web user (or reset one); the password is read from stdin or asked for."""
    from bridgetwin.defects import DefectProject

    password = sys.stdin.readline().rstrip("\n") if not sys.stdin.isatty() else typer.prompt("password", hide_input=True, confirmation_prompt=True)
    with DefectProject(project, db, user) as defects:
        created = defects.add_user(name, password, role)
    _emit(as_json, {"name": created["name"], "role": created["role"]}, _said, f"user {created['name']}: {created['role']}")


@app.command("serve")
def serve_command(
    project: Path = typer.Argument(..., metavar="PROJECT", help="Project folder of `bridgetwin defects init`."),
    db: str | None = _DB,
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on."),
    port: int = typer.Option(8000, "--port", help="Port to listen on."),
) -> None:
    """Web app: the model with its defects, documents, placing defects; users by role."""
    from bridgetwin.web.app import serve

    console.print(f"serving {project} on http://{host}:{port}/")
    serve(project, db, host, port)


def _called_from(frame, test) -> bool:
    """Whether ``test`` holds for the code of ``frame`` or of any frame that called it."""
    while frame is not None:
        if test(frame.f_code):
            return True
        frame = frame.f_back
    return False


def _inside_import(frame) -> bool:
    """Whether ``frame`` runs inside an ``import`` statement."""
    return _called_from(frame, lambda code: code.co_filename.startswith("<frozen importlib"))


def _starting_or_joining_a_thread(frame) -> bool:
    """Whether ``frame`` runs inside ``threading.Thread.start`` or ``join``."""
    import threading

    codes = (threading.Thread.start.__code__, threading.Thread.join.__code__)
    return _called_from(frame, lambda code: code in codes)


def _watch_interrupts() -> list[int]:
    """Install a Ctrl-C handler that raises KeyboardInterrupt as Python's does and also
    records the press in the returned list (left empty outside the main thread).

    A press that lands inside an import is raised 50 ms later, once the import is done: an
    import cut short leaves half-initialised extension modules behind, and libraries that
    import optional modules under ``except BaseException`` (trimesh) went on with them, to
    a traceback or a segmentation fault instead of exit code 130. So is a press that lands
    while the main thread starts another thread or waits for one to end: scipy's KD-tree
    queries with ``workers`` start and join their threads so, and unwinding before they
    ended freed the query's arrays under them (a segmentation fault in 1 of 50 runs of the
    Ctrl-C test under load)."""
    import signal
    import threading

    pressed: list[int] = []

    def on_interrupt(signum, frame):
        pressed.append(signum)
        if _inside_import(frame) or _starting_or_joining_a_thread(frame):
            again = threading.Timer(0.05, os.kill, (os.getpid(), signum))
            again.daemon = True
            again.start()
            return
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGINT, on_interrupt)
    except ValueError:  # not the main thread: Python's own handler stays
        pass
    return pressed


def _run_app() -> int | None:
    """Run the app and return its exit code: a bridgetwin error becomes one line and its
    code (2, or 3 for a partial result), as does a file system error (2), a usage error one
    line and 64, Ctrl-C 130."""
    import logging

    try:
        return app(standalone_mode=False, prog_name="bridgetwin")
    except BridgetwinError as error:
        logging.getLogger("bridgetwin").debug("traceback of the error below", exc_info=True)
        print(f"bridgetwin: error: {error}", file=sys.stderr)
        sys.exit(error.exit_code)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except UsageError as error:
        if type(error).__name__ == "NoArgsIsHelpError":  # a group without its command: its help
            print(error.format_message(), file=sys.stderr)
        else:
            where = f" (see '{error.ctx.command_path} --help')" if error.ctx is not None else ""
            print(f"bridgetwin: error: {error.format_message()}{where}", file=sys.stderr)
        sys.exit(EXIT_USAGE)
    except OSError as error:
        # a path the system refuses (a name too long, no permission, a full disk) that no
        # stage checked first: the data cannot work, so one line as for a bridgetwin error
        logging.getLogger("bridgetwin").debug("traceback of the error below", exc_info=True)
        where = f"{error.filename}: " if error.filename is not None else ""
        print(f"bridgetwin: error: {where}{error.strerror or error}; check the path, its permissions "
              "and the free space", file=sys.stderr)
        sys.exit(BridgetwinError.exit_code)
    except Exception as error:
        # click (bundled by typer) signals Ctrl-C in a prompt with Abort
        if type(error).__name__ == "Abort":
            return EXIT_INTERRUPTED
        if hasattr(error, "format_message"):
            print(f"bridgetwin: error: {error.format_message()}", file=sys.stderr)
            sys.exit(getattr(error, "exit_code", 1) or 1)
        raise


def main() -> None:
    """Console entry point: run the app and exit with its code; after Ctrl-C always 130."""
    pressed = _watch_interrupts()
    try:
        code = _run_app()
    except BaseException:
        if not pressed:
            raise
        # a library caught the KeyboardInterrupt and failed otherwise (a module half
        # imported, an aborted write): the run still ends as interrupted
        code = EXIT_INTERRUPTED
    if pressed:  # also when a library caught the KeyboardInterrupt and went on (trimesh
        code = EXIT_INTERRUPTED  # falls back on any exception): the press still counts
    if code == EXIT_INTERRUPTED:
        print("bridgetwin: interrupted", file=sys.stderr)
        # the interrupted work has unwound (partial files removed on the way); a native
        # library's worker threads may still run, and tearing the interpreter down under
        # them crashed now and then (SIGSEGV instead of 130)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
    if isinstance(code, int) and code:
        sys.exit(code)


if __name__ == "__main__":
    main()
