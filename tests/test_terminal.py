"""What the command line shows: JSON of results, verbosity, progress only on terminals."""

import io
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.console import Console

from bridgetwin.terminal import Terminal, to_json


@dataclass(frozen=True)
class Done:
    path: Path
    count: int


def test_results_become_json_with_paths_numbers_and_dataclasses_made_plain():
    data = {"file": Path("/a/b.laz"), "n": np.int64(3), "xyz": np.zeros(2), "done": Done(Path("x"), 2), "ids": (1, 2)}
    assert json.loads(to_json(data)) == {"file": "/a/b.laz", "n": 3, "xyz": [0.0, 0.0],
                                         "done": {"path": "x", "count": 2}, "ids": [1, 2]}


def test_quiet_silences_messages_and_verbose_sets_the_log_level():
    stream = io.StringIO()
    terminal = Terminal(Console(file=stream), verbosity=-1)
    terminal.say("hidden")
    assert stream.getvalue() == "" and logging.getLogger("bridgetwin").level == logging.ERROR
    terminal.set_verbosity(2)
    terminal.say("shown")
    assert "shown" in stream.getvalue() and logging.getLogger("bridgetwin").level == logging.DEBUG
    terminal.set_verbosity(0)
    assert logging.getLogger("bridgetwin").level == logging.WARNING


def test_no_progress_is_drawn_into_a_file_even_when_colour_is_forced():
    stream = io.StringIO()
    terminal = Terminal(Console(file=stream, force_terminal=True))
    with terminal.progress("reading") as steps:
        steps.update("read", 5, 10)
        steps.advance("pier_1")
    assert not terminal.shows_progress and stream.getvalue() == ""
