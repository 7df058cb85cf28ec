"""The build stage's output in a project folder: the IFC 4.3 model ``bridge.ifc``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class ModelOutput:
    """Where the build stage writes in ``folder``: the one place that knows the name.

    >>> ModelOutput("out").ifc.as_posix()
    'out/bridge.ifc'
    """

    folder: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def ifc(self) -> Path:
        """The IFC 4.3 model."""
        return self.folder / "bridge.ifc"

    def files(self) -> list[Path]:
        """What a finished run leaves: the IFC model."""
        return [self.ifc]
