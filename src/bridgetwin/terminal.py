"""What the command line shows besides its results: how much it says, progress bars,
results as JSON, and its exit codes.

Results go to stdout (a table, or JSON with ``--json``); everything for the person at
the terminal (what was written, progress, errors) goes to stderr. ``-q`` keeps stderr to
errors, ``-v`` / ``-vv`` show the library's log at INFO / DEBUG level. Progress bars are
drawn only when stderr is a terminal and ``-q`` is not given, so logs and pipes stay clean.
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, is_dataclass
from pathlib import Path

from rich.console import Console

#: exit codes of the command line (documented in README.md)
EXIT_OK = 0
EXIT_DATA = 2  # a BridgetwinError: the data or a value cannot work (BridgetwinError.exit_code)
EXIT_PARTIAL = 3  # part of the result was made (PartialResultError.exit_code)
EXIT_USAGE = 64  # the command line itself is wrong: unknown option or command, missing argument (BSD EX_USAGE)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)

#: the logger every bridgetwin module logs under (``logging.getLogger(__name__)``)
LOGGER = "bridgetwin"


class Terminal:
    """The stderr side of the command line: verbosity, messages and progress bars.

    verbosity : -1 quiet (errors only), 0 normal, 1 INFO log, 2 DEBUG log
    console : where messages and bars go (stderr)
    """

    def __init__(self, console: Console | None = None, verbosity: int = 0) -> None:
        self.console = console or Console(stderr=True)
        self.verbosity = 0
        self.set_verbosity(verbosity)

    def set_verbosity(self, verbosity: int) -> None:
        """Apply ``-q`` (-1) / ``-v`` (1) / ``-vv`` (2): the console's quiet switch and the
        level of the ``bridgetwin`` logger (WARNING by default)."""
        self.verbosity = int(verbosity)
        self.console.quiet = self.verbosity < 0
        level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(self.verbosity, logging.DEBUG)
        logger = logging.getLogger(LOGGER)
        logger.setLevel(level)
        if not any(getattr(h, "_bridgetwin", False) for h in logger.handlers):
            from rich.logging import RichHandler

            handler = RichHandler(console=self.console, show_path=False, rich_tracebacks=False)
            handler._bridgetwin = True  # type: ignore[attr-defined]
            logger.addHandler(handler)
        for handler in logger.handlers:
            if getattr(handler, "_bridgetwin", False):
                handler.console = self.console  # type: ignore[attr-defined]

    @property
    def quiet(self) -> bool:
        return self.verbosity < 0

    @property
    def shows_progress(self) -> bool:
        """True when bars are drawn: stderr is a real terminal and not ``-q``."""
        isatty = getattr(self.console.file, "isatty", None)
        try:
            tty = bool(isatty and isatty())
        except ValueError:  # a closed stream
            tty = False
        return tty and not self.quiet and not self.console.is_dumb_terminal

    def say(self, message: str) -> None:
        """A line for the person at the terminal (stderr), with the time; none with ``-q``."""
        self.console.log(message)

    @contextmanager
    def progress(self, description: str, labels: dict[str, str] | None = None) -> Iterator[Steps]:
        """A progress display on stderr for one long step (see :class:`Steps`); nothing is
        drawn when :attr:`shows_progress` is False. The bars vanish when the step ends."""
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
        )

        with Progress(
            SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
            MofNCompleteColumn(), TimeElapsedColumn(),
            console=self.console, transient=True, disable=not self.shows_progress,
        ) as bar:
            yield Steps(bar, description, labels or {}, self)


class Steps:
    """Callbacks a library function reports its progress through.

    - :meth:`update` ``(step, done, total)``: a bar per step ("read", "score" ...);
    - :meth:`advance` ``(name)``: one more item done, of an unknown total (mesh instances);
    - :meth:`note` ``(message)``: a message of a stage (``say`` callbacks): printed above
      the bar and shown as its description.
    """

    def __init__(self, bar, description: str, labels: dict[str, str], terminal: Terminal) -> None:
        self._bar = bar
        self._labels = labels
        self._terminal = terminal
        self._tasks: dict[str, int] = {}
        self._main = bar.add_task(description, total=None)

    def update(self, step: str, done: int, total: int | None) -> None:
        if step not in self._tasks:
            self._tasks[step] = self._bar.add_task(self._labels.get(step, step), total=total)
        self._bar.update(self._tasks[step], completed=done, total=total)

    def advance(self, name: str) -> None:
        self._bar.update(self._main, advance=1, description=name)

    def note(self, message: str) -> None:
        self._terminal.say(message)
        self._bar.update(self._main, description=message.split(":", 1)[0])


def to_json(value) -> str:
    """``value`` as indented JSON; paths become strings, dataclasses dicts, numpy values
    plain numbers and lists."""

    def plain(item):
        if isinstance(item, Path):
            return str(item)
        if is_dataclass(item) and not isinstance(item, type):
            return asdict(item)
        if hasattr(item, "tolist"):
            return item.tolist()
        if isinstance(item, (set, frozenset, tuple)):
            return list(item)
        return str(item)

    return json.dumps(value, indent=2, default=plain, ensure_ascii=False)


def report(as_json: bool, data, say, *lines: str) -> None:
    """Print a command's result: ``data`` as JSON on stdout with ``--json``, else each of
    ``lines`` through ``say`` (stderr, silent with ``-q``)."""
    if as_json:
        sys.stdout.write(to_json(data) + "\n")
        sys.stdout.flush()
        return
    for line in lines:
        say(line)
