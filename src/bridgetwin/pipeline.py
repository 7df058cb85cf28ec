"""A bridge project from ``project.toml`` to ``bridge.ifc`` and ``report.html``.

The project file is a declarative list of stages; each section's options are those of the
stage's config dataclass, checked (names and types) before any data is read::

    [project]
    name = "Viaduc du Lac"          # IfcProject name; seeds the stable GlobalIds
    cloud = "scan.laz"              # paths are relative to the project file
    templates = "templates"
    axis = "axis.csv"               # optional: else estimated from the cloud
    ontology = "bridge.ttl"         # optional: else the built-in ontology
    epsg = 2056                     # optional: else the cloud's CRS
    output = "out"
    truth = "truth"                 # optional ground truth (synthetic data) for the report

    [prepare]                       # bridgetwin.prepare.PrepareConfig
    spacing = 0.05

    [segment]                       # bridgetwin.segment.SegmentConfig, by group
    match.uncertain = "accept"      # a dotted key, or a table [segment.match]
    match.t1 = 0.8

    [mesh]                          # MeshOptions below
    method = "auto"
    partition.cells = [20, 2, 1]    # bridgetwin.mesh.MeshConfig, by group

    [model]                         # ModelOptions below
    language = "de"                 # names in en (default), de, fr or it
    author = "A. Muster"
    organisation = "Ingenieurbüro Muster"

    [report]                        # ReportOptions below
    express_rules = true

A stage reruns only when its inputs or options changed since the last run (their
fingerprints are kept in ``OUTPUT/state.json``) or its outputs are missing.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from bridgetwin.core.config import config_from_table
from bridgetwin.core.errors import BridgetwinError, ProjectError
from bridgetwin.core.run import RunResult
from bridgetwin.core.schema import check_object, read_json_file
from bridgetwin.evaluate.timing import StepTimes
from bridgetwin.io.atomic import atomic_path
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.prepare.config import PrepareConfig
from bridgetwin.segment.config import SegmentConfig

STAGES = ("prepare", "segment", "mesh", "build")


@dataclass(frozen=True)
class ProjectPaths:
    """The ``[project]`` section: names and files of the project."""

    name: str = "bridgetwin"
    cloud: str = ""
    templates: str = ""
    axis: str | None = None
    ontology: str | None = None
    epsg: int | None = None
    output: str = "out"
    truth: str | None = None


@dataclass(frozen=True)
class MeshOptions:
    """The ``[mesh]`` section: method (partition | sweep | auto | alpha | bpa | poisson),
    whether a run in which some instances fail to mesh goes on to build
    (``allow_partial``), and every option of :class:`MeshConfig` by group
    (``partition.cells = [20, 2, 1]``, ``partition.overlap = 0.1``,
    ``simplify.simplify_tolerance = 0`` to keep the meshes unsimplified)."""

    method: str = "auto"
    allow_partial: bool = False
    config: MeshConfig = field(default_factory=MeshConfig)


def _mesh_options(table: dict[str, Any], where: str) -> MeshOptions:
    """The ``[mesh]`` section: the stage's own keys, the rest :class:`MeshConfig`'s."""
    own = {key: table[key] for key in ("method", "allow_partial") if key in table}
    rest = {key: value for key, value in table.items() if key not in own}
    if isinstance(rest.get("simplify"), bool):  # the switch of older project files
        rest["simplify.simplify_tolerance"] = MeshConfig().simplify.simplify_tolerance if rest.pop("simplify") else 0.0
    options = config_from_table(MeshOptions, own, where)
    return replace(options, config=config_from_table(MeshConfig, rest, where))


@dataclass(frozen=True)
class ModelOptions:
    """The ``[model]`` section: the language of the names (en, de, fr, it), the author
    and organisation of the file, whether the elements are placed along an IfcAlignment
    fitted to the axis (``alignment``) and how closely it follows the axis (metres)."""

    language: str = "en"
    author: str | None = None
    organisation: str | None = None
    alignment: bool = True
    alignment_tolerance: float = 0.2


@dataclass(frozen=True)
class ReportOptions:
    """The ``[report]`` section: ``express_rules`` runs IfcOpenShell's WHERE and global
    rules on the model as well as the schema check (about 15 s more on a demo model)."""

    express_rules: bool = True


@dataclass(frozen=True)
class ProjectOutputs:
    """Where each stage writes in a project's output folder: one output object per stage,
    each of which owns the layout of what it writes. Stages, the report and the
    structural analysis ask these objects for paths and records."""

    folder: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def prepare(self):
        """:class:`~bridgetwin.prepare.folder.PrepareOutput` of the project."""
        from bridgetwin.prepare.folder import PrepareOutput

        return PrepareOutput(self.folder)

    @property
    def segment(self):
        """:class:`~bridgetwin.segment.folder.SegmentOutput` of the project."""
        from bridgetwin.segment.folder import SegmentOutput

        return SegmentOutput(self.folder / "segment")

    @property
    def mesh(self):
        """:class:`~bridgetwin.mesh.folder.MeshOutput` of the project."""
        from bridgetwin.mesh.folder import MeshOutput

        return MeshOutput(self.folder / "meshes")

    @property
    def model(self):
        """:class:`~bridgetwin.model.folder.ModelOutput` of the project."""
        from bridgetwin.model.folder import ModelOutput

        return ModelOutput(self.folder)

    @property
    def structural(self):
        """:class:`~bridgetwin.structural.folder.StructuralOutput` of the project."""
        from bridgetwin.structural.folder import StructuralOutput

        return StructuralOutput(self.folder / "structural")

    @property
    def report(self) -> Path:
        return self.folder / "report.html"

    @property
    def state(self) -> Path:
        """The fingerprints of the last run's stages."""
        return self.folder / "state.json"


@dataclass(frozen=True)
class Project:
    """A checked project: resolved paths and one config per stage."""

    file: Path
    name: str
    cloud: Path
    templates: Path
    axis: Path | None
    ontology: Path | None
    epsg: int | None
    output: Path
    truth: Path | None
    prepare: PrepareConfig = field(default_factory=PrepareConfig)
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    mesh: MeshOptions = field(default_factory=MeshOptions)
    report_options: ReportOptions = field(default_factory=ReportOptions)
    model: ModelOptions = field(default_factory=ModelOptions)

    @property
    def outputs(self) -> ProjectOutputs:
        """The output object of every stage in the output folder."""
        return ProjectOutputs(self.output)

    @property
    def prepared(self) -> Path:
        return self.outputs.prepare.cloud

    @property
    def segmented(self) -> Path:
        return self.outputs.segment.folder

    @property
    def labeled(self) -> Path:
        return self.outputs.segment.labeled

    @property
    def meshes(self) -> Path:
        return self.outputs.mesh.folder

    @property
    def ifc(self) -> Path:
        return self.outputs.model.ifc

    @property
    def report(self) -> Path:
        return self.outputs.report

    @property
    def axis_used(self) -> Path:
        """The axis the stages after segmentation use: given, else the estimated one."""
        return self.axis if self.axis is not None else self.outputs.segment.axis


SECTIONS: dict[str, type] = {
    "project": ProjectPaths,
    "prepare": PrepareConfig,
    "segment": SegmentConfig,
    "mesh": MeshOptions,
    "model": ModelOptions,
    "report": ReportOptions,
}


def _section(name: str, cls: type, table: dict[str, Any], where: str) -> Any:
    try:
        return _mesh_options(table, where) if name == "mesh" else config_from_table(cls, table, where)
    except BridgetwinError as error:  # a bound a config checks itself names neither file nor section
        message = str(error)
        raise ProjectError(message if message.startswith(where) else f"{where} {message}") from None


def load_project(path: str | Path, allow_outside: bool = False) -> Project:
    """Read and check ``project.toml``: every option, every input file, the ontology and
    the EPSG code, before any point is read.

    Every path but the cloud's must resolve inside the project file's folder, so a project
    file cannot make a run write (or read templates, axis, ontology, truth) elsewhere on
    disk; ``allow_outside`` lifts this. The cloud may lie anywhere: it is only read.
    """
    path = Path(path)
    if not path.is_file():
        raise ProjectError(f"{path}: project file not found")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ProjectError(f"{path}: not valid TOML ({error})") from None
    unknown = sorted(set(table) - set(SECTIONS))
    if unknown:
        raise ProjectError(f"{path}: unknown section [{unknown[0]}]; sections are {', '.join(SECTIONS)}")
    for name, value in table.items():
        if not isinstance(value, dict):
            raise ProjectError(f"{path}: '{name}' must be a section [{name}]")
    try:
        configs = {name: _section(name, cls, table.get(name, {}), f"{path}: [{name}]") for name, cls in SECTIONS.items()}
    except BridgetwinError as error:
        raise ProjectError(str(error)) from None
    return _resolve(path, configs, allow_outside)


def _resolve(path: Path, configs: dict[str, Any], allow_outside: bool) -> Project:
    paths: ProjectPaths = configs["project"]
    base = path.parent.resolve()

    def inside(key: str, value: str) -> Path:
        resolved = (base / value).resolve()
        if key != "cloud" and not allow_outside and not resolved.is_relative_to(base):
            raise ProjectError(
                f"{path}: [project] {key} = '{value}' lies outside the project folder {base}; "
                "keep it inside, or run with --allow-outside to use it there"
            )
        return resolved

    def existing(key: str, value: str | None, required: bool) -> Path | None:
        if not value:
            if required:
                raise ProjectError(f"{path}: [project] {key} is required")
            return None
        resolved = inside(key, value)
        if not resolved.exists():
            raise ProjectError(f"{path}: [project] {key} = '{value}': {resolved} not found")
        return resolved

    project = Project(
        file=path,
        name=paths.name,
        cloud=existing("cloud", paths.cloud, True),
        templates=existing("templates", paths.templates, True),
        axis=existing("axis", paths.axis, False),
        ontology=existing("ontology", paths.ontology, False),
        epsg=paths.epsg,
        output=inside("output", paths.output or "."),
        truth=existing("truth", paths.truth, False),
        prepare=configs["prepare"],
        segment=configs["segment"],
        mesh=configs["mesh"],
        report_options=configs["report"],
        model=configs["model"],
    )
    _check_output_apart(project, path, paths.output)
    _check_model_inputs(project)
    return project


def _check_output_apart(project: Project, path: Path, given: str) -> None:
    """The output folder must not lie in an input folder, nor an input in a folder the
    stages write: a run would overwrite its own templates, truth or cloud."""
    outputs = project.outputs
    written = [outputs.segment.folder, outputs.mesh.folder, outputs.prepare.cloud, outputs.model.ifc]
    for key in ("cloud", "templates", "truth", "axis", "ontology"):
        source = getattr(project, key)
        if source is None:
            continue
        if (source.is_dir() and project.output.is_relative_to(source)) or any(
            source == target or source.is_relative_to(target) for target in written
        ):
            raise ProjectError(
                f"{path}: [project] output = '{given}' would write over the {key} ({source}); choose another output folder"
            )


def _check_model_inputs(project: Project) -> None:
    """The ontology and the EPSG code fail here, before any data is read."""
    from bridgetwin.model.objects import check_inputs
    from bridgetwin.model.ontology import load_ontology
    from bridgetwin.mesh.workflow import check_mesh_options

    load_ontology(project.ontology)
    try:
        settings = _model_settings(project)
    except BridgetwinError as error:
        raise ProjectError(f"{project.file}: [model] {error}") from None
    if project.epsg is not None:
        check_inputs(settings)
    try:
        check_mesh_options(project.mesh.method)
    except BridgetwinError as error:
        raise ProjectError(f"{project.file}: [mesh] {error}") from None


# --- stages --------------------------------------------------------------------------


def _file_stamp(path: Path | None) -> Any:
    if path is None:
        return None
    if path.is_dir():
        return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in path.iterdir() if p.is_file())
    stat = path.stat()
    return [str(path), stat.st_size, stat.st_mtime_ns]


def _fingerprint(*parts: Any) -> str:
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Stage:
    """One stage: how to run it, what it reads (for the fingerprint) and its output object
    in the project (whose ``files()`` a finished run leaves).

    Every stage runs as ``run(project, say) -> summary`` (a JSON-ready dict)."""

    name: str
    run: Callable[[Project, Callable[[str], None]], dict]
    inputs: Callable[[Project], list[Any]]
    output: Callable[[ProjectOutputs], Any]

    def outputs(self, project: Project) -> list[Path]:
        """The files a finished run of this stage leaves in ``project``."""
        return self.output(project.outputs).files()


def _prepare(project: Project, say: Callable[[str], None]) -> dict:
    from bridgetwin.prepare.workflow import prepare_file

    report = prepare_file(project.cloud, project.prepared, project.prepare)
    say(f"prepare: {report.points_in:,} -> {report.points_out:,} points")
    return asdict(report)


def _segment(project: Project, say: Callable[[str], None]) -> dict:
    from bridgetwin.segment.workflow import segment_files

    result = segment_files(
        project.prepared, project.templates, project.segmented, project.axis, project.segment,
        ontology_path=project.ontology,
    )
    kept = int(result.kept.sum())
    say(f"segment: {result.operations} template searches, {len(result.matches)} matches of which {kept} kept, "
        f"{len(result.uncertain())} uncertain")
    return {"operations": result.operations, "kept": kept, "uncertain": len(result.uncertain()), "timings": result.timings}


def _mesh(project: Project, say: Callable[[str], None]) -> dict:
    from bridgetwin.mesh.workflow import mesh_files

    options = project.mesh
    results = mesh_files(
        project.labeled, project.meshes, options.method, project.axis_used, project.templates,
        options.config, allow_partial=options.allow_partial,
        instances=project.segmented,
    )
    failed = [r.name for r in results if not r.ok]
    say(f"mesh: {len(results) - len(failed)} of {len(results)} instances meshed" + (f"; failed: {', '.join(failed)}" if failed else ""))
    for line in (line for result in results for line in result.warnings):
        say(f"mesh: warning: {line}")
    return {"instances": len(results), "failed": failed}


def _build(project: Project, say: Callable[[str], None]) -> dict:
    from bridgetwin.model.workflow import build_ifc_file

    settings = replace(_model_settings(project), report=project.report.name)
    result = build_ifc_file(
        project.labeled, project.meshes, project.ifc, project.ontology, settings, epsg=project.epsg,
        axis=project.axis_used if project.model.alignment and project.axis_used.is_file() else None,
        alignment=project.model.alignment,
    )
    say(f"build: {sum(result.counts.values())} elements in {result.path}")
    for note in result.notes:
        say(f"build: {note}")
    return {"counts": result.counts, "epsg": result.epsg}


def _model_settings(project: Project):
    from bridgetwin.model.config import ModelSettings

    options = project.model
    return ModelSettings(
        project_name=project.name, epsg=project.epsg, language=options.language, author=options.author,
        organisation=options.organisation, alignment_tolerance=options.alignment_tolerance,
    )


PIPELINE: tuple[Stage, ...] = (
    Stage("prepare", _prepare, lambda p: [_file_stamp(p.cloud), asdict(p.prepare)], lambda o: o.prepare),
    Stage(
        "segment",
        _segment,
        lambda p: [_file_stamp(p.templates), _file_stamp(p.axis), asdict(p.segment)],
        lambda o: o.segment,
    ),
    Stage("mesh", _mesh, lambda p: [asdict(p.mesh)], lambda o: o.mesh),
    Stage(
        "build",
        _build,
        lambda p: [p.name, p.epsg, _file_stamp(p.ontology), asdict(p.model)],
        lambda o: o.model,
    ),
)


#: what ``state.json`` holds per stage
STATE_SPEC = {"fingerprint": str, "seconds": float, "summary": dict}


def _read_state(path: Path, say: Callable[[str], None]) -> dict:
    """The stage fingerprints of the last run; {} when there is none. The state is only a
    cache: one that is broken or of another shape makes every stage run again."""
    if not path.is_file():
        return {}
    try:
        state = check_object(read_json_file(path, "run state", ""), {}, str(path), "")
        for stage in PIPELINE:
            if stage.name in state:
                check_object(state[stage.name], STATE_SPEC, f"{path}: {stage.name}", "")
    except BridgetwinError as error:
        say(f"{str(error).rstrip('; ')}; running every stage again")
        return {}
    return state


def run_project(project: Project, say: Callable[[str], None] = lambda _: None, force: bool = False) -> RunResult:
    """Run the stages of ``project`` whose inputs changed, then write the report.

    The output folder is locked for the run: a second run into it is refused at once
    (:class:`OutputBusyError`), and what a killed run left half-written is removed."""
    from bridgetwin.io.lock import output_lock

    with output_lock(project.output, folder=True):
        return _run_stages(project, say, force)


def _run_stages(project: Project, say: Callable[[str], None], force: bool) -> RunResult:
    state_path = project.outputs.state
    state = _read_state(state_path, say)
    times = StepTimes()
    ran, reused, summaries = [], [], {}
    upstream = ""
    changed = force
    for stage in PIPELINE:
        fingerprint = _fingerprint(stage.name, upstream, stage.inputs(project))
        previous = state.get(stage.name, {})
        fresh = previous.get("fingerprint") == fingerprint and all(p.exists() for p in stage.outputs(project))
        if fresh and not changed:
            reused.append(stage.name)
            summaries[stage.name] = previous.get("summary", {})
            times.reuse(stage.name, float(previous.get("seconds", 0.0)))
            say(f"{stage.name}: unchanged, reusing {stage.outputs(project)[0].name}")
        else:
            changed = True  # every later stage depends on this one's output
            with times.step(stage.name):
                summaries[stage.name] = stage.run(project, say)
            ran.append(stage.name)
            state[stage.name] = {
                "fingerprint": fingerprint,
                "seconds": times.steps[-1].seconds,
                "summary": summaries[stage.name],
            }
            with atomic_path(state_path) as tmp:
                tmp.write_text(json.dumps(state, indent=2, default=str))
        upstream = fingerprint
    result = RunResult(project, ran, reused, summaries, times)
    from bridgetwin.report.build import project_report

    with times.step("report"):
        project_report(result)
    say(f"report: {project.report}")
    return result


def write_project_file(path: Path, values: dict[str, dict[str, Any]]) -> Path:
    """Write a project file from section -> option -> value (strings, numbers, booleans)."""

    def literal(value: Any) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, (int, float)):
            return repr(value)
        return json.dumps(str(value))

    lines = []
    for section, options in values.items():
        lines.append(f"[{section}]")
        lines.extend(f"{key} = {literal(value)}" for key, value in options.items() if value is not None)
        lines.append("")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")
    return path


def run_demo(folder: str | Path, say: Callable[[str], None] = lambda _: None) -> RunResult:
    """Make the synthetic demo bridge in ``folder`` (once), write its project file and run
    every stage on it; the report compares the results with the ground truth."""
    from bridgetwin.synth.output import write_synth
    from bridgetwin.synth.run import synthesize

    folder = Path(folder)
    synth = folder / "synth"
    if not (synth / "truth" / "truth.json").is_file() or not (synth / "scan.laz").is_file():
        say("synth: building and scanning the demo bridge")
        made = synthesize("demo")
        written = write_synth(made.bridge, synth, made.cloud, made.templates)
        say(f"synth: {written.points:,} points, {written.meshes} element meshes, {written.templates} templates")
    project_file = write_project_file(
        folder / "project.toml",
        {
            "project": {
                "name": "bridgetwin demo",
                "cloud": "synth/scan.laz",
                "templates": "synth/templates",
                "truth": "synth/truth",
                "epsg": 2056,
                "output": "out",
            },
            "prepare": {"spacing": 0.05},
            "segment": {"match.uncertain": "accept"},
            "mesh": {"method": "auto"},
        },
    )
    return run_project(load_project(project_file), say)
