"""The prepare stage's output in a project folder: the prepared cloud ``prepared.laz``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class PrepareOutput:
    """Where the prepare stage writes in ``folder``: the one place that knows the name.

    >>> PrepareOutput("out").cloud.as_posix()
    'out/prepared.laz'
    """

    folder: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))

    @property
    def cloud(self) -> Path:
        """The cropped, cleaned and subsampled cloud."""
        return self.folder / "prepared.laz"

    def files(self) -> list[Path]:
        """What a finished run leaves: the prepared cloud."""
        return [self.cloud]
