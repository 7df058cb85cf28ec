"""What a pipeline run did: the type ``pipeline`` returns and ``report`` reads.

It lives here, below both, so that ``pipeline`` (which writes the report at the end of a
run) and ``report`` (which reads the run) import it and not each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # annotation only: evaluate.timing imports nothing of bridgetwin
    from bridgetwin.evaluate.timing import StepTimes


class ReportSettings(Protocol):
    """The ``[report]`` options a report reads."""

    express_rules: bool


class RunProject(Protocol):
    """What a report needs to know of a project: its name and the files of its stages
    (``bridgetwin.pipeline.Project`` is one)."""

    file: Path
    name: str
    cloud: Path
    truth: Path | None
    output: Path
    report_options: ReportSettings

    @property
    def outputs(self) -> Any:
        """The stages' output objects (``bridgetwin.pipeline.ProjectOutputs``): ``.segment``,
        ``.mesh``, ``.model``, ``.structural``, each owning its folder's layout."""

    @property
    def prepared(self) -> Path: ...

    @property
    def segmented(self) -> Path: ...

    @property
    def labeled(self) -> Path: ...

    @property
    def meshes(self) -> Path: ...

    @property
    def ifc(self) -> Path: ...

    @property
    def report(self) -> Path: ...

    @property
    def axis_used(self) -> Path: ...


@dataclass
class RunResult:
    """What :func:`bridgetwin.pipeline.run_project` did: the stages it ran and reused,
    each stage's summary (JSON-ready) and the time and memory of every step."""

    project: RunProject
    ran: list[str]
    reused: list[str]
    summaries: dict[str, Any]
    times: StepTimes
