"""Command line: one command per stage. It parses arguments and calls the library; every
:class:`BridgetwinError` becomes one line on stderr and exit code 2."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console

from bridgetwin.core.errors import BridgetwinError

app = typer.Typer(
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


# --- info (io) -------------------------------------------------------------------------


# --- prepare -----------------------------------------------------------------------------


# --- synth -------------------------------------------------------------------------------


# --- segment, review, template, evaluate segmentation -----------------------------------


# --- mesh, evaluate mesh ----------------------------------------------------------------


# --- build, run ---------------------------------------------------------------------------


# --- demo ---------------------------------------------------------------------------------


def main() -> None:
    """Console entry point: run the app, turning bridgetwin errors into one line."""
    try:
        app(standalone_mode=False)
    except BridgetwinError as error:
        print(f"bridgetwin: error: {error}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("bridgetwin: interrupted", file=sys.stderr)
        sys.exit(130)
    except SystemExit:
        raise
    except Exception as error:  # click usage errors arrive here with standalone_mode=False
        import click

        if isinstance(error, click.exceptions.Abort):
            print("bridgetwin: aborted", file=sys.stderr)
            sys.exit(130)
        if isinstance(error, click.ClickException):
            print(f"bridgetwin: error: {error.format_message()}", file=sys.stderr)
            sys.exit(2)
        raise


if __name__ == "__main__":
    main()
