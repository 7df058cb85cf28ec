"""The command line's own behaviour: version, verbosity, progress bars, JSON results and
exit codes (64 for a wrong command line, 2 for data that cannot work, 130 for Ctrl-C)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.main import get_command

import bridgetwin
from bridgetwin.cli import app, main
from bridgetwin.core.types import PointCloud
from bridgetwin.io import write_cloud
from bridgetwin.terminal import EXIT_INTERRUPTED, EXIT_USAGE

SRC = Path(__file__).resolve().parents[1] / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC), "COLUMNS": "100"}
#: commands that print nothing to report: the web server
NOT_REPORTING = {"serve"}


def run(monkeypatch, capsys, *args):
    """The console entry point in-process; returns (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["bridgetwin", *map(str, args)])
    code = 0
    try:
        main()
    except SystemExit as exit_:
        code = exit_.code
    out = capsys.readouterr()
    return code, out.out, out.err


def run_in_pty(*args: str) -> tuple[int, str]:
    """Run the command line with stdin, stdout and stderr on a pseudo-terminal."""
    master, slave = os.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "bridgetwin.cli", *args], stdin=slave, stdout=slave,
                            stderr=slave, env=ENV, close_fds=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(), b"".join(chunks).decode("utf-8", "replace")


@pytest.fixture
def cloud_file(tmp_path, rng):
    cloud = PointCloud(rng.uniform(0, 20, (3000, 3)), intensity=rng.integers(0, 65536, 3000),
                       label=np.repeat([1, 2, 3], 1000), instance=np.ones(3000, np.int32))
    return write_cloud(cloud, tmp_path / "cloud.laz")


def _commands(group, prefix=()):
    for name, command in sorted(group.commands.items()):
        if hasattr(command, "commands"):
            yield from _commands(command, (*prefix, name))
        else:
            yield " ".join((*prefix, name)), command


def test_version_prints_the_package_version(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "--version")
    assert code == 0 and out.strip() == f"bridgetwin {bridgetwin.__version__}"


def test_every_command_that_reports_something_has_json():
    missing = [name for name, command in _commands(get_command(app))
               if name not in NOT_REPORTING and "--json" not in {o for p in command.params for o in p.opts}]
    assert missing == []


@pytest.mark.parametrize(
    "args, words",
    [
        (["prepare", "IN.laz", "-o", "out.laz", "--no-such-option"], "No such option: --no-such-option"),
        (["segmant"], "No such command 'segmant'"),
        (["info"], "Missing argument"),
        (["prepare", "IN.laz", "-o", "out.laz", "--spacing", "fine"], "Invalid value for '--spacing'"),
        (["-q", "-v", "info", "x.laz"], "-q or -v"),
        (["defects", "list", "--no-such"], "No such option"),
    ],
)
def test_a_wrong_command_line_exits_64_with_one_line(monkeypatch, capsys, tmp_path, args, words):
    code, out, err = run(monkeypatch, capsys, *args)
    assert code == EXIT_USAGE == 64
    assert err.count("\n") == 1 and err.startswith("bridgetwin: error: ") and words in err, err
    assert "Traceback" not in out + err


def test_a_group_without_its_command_shows_its_help_and_exits_64(monkeypatch, capsys):
    code, out, err = run(monkeypatch, capsys, "defects")
    assert code == EXIT_USAGE and "init" in out + err


def test_data_that_cannot_work_still_exits_2(monkeypatch, capsys, tmp_path):
    code, _, err = run(monkeypatch, capsys, "info", tmp_path / "missing.laz")
    assert code == 2 and err.count("\n") == 1 and "not found" in err


def test_quiet_keeps_stderr_empty_and_the_result_on_stdout(monkeypatch, capsys, cloud_file, tmp_path):
    code, out, err = run(monkeypatch, capsys, "-q", "prepare", cloud_file, "-o", tmp_path / "p.laz", "--spacing", "0.5")
    assert (code, out, err) == (0, "", "")
    assert (tmp_path / "p.laz").is_file()
    code, out, err = run(monkeypatch, capsys, "prepare", cloud_file, "-o", tmp_path / "q.laz", "--spacing", "0.5")
    assert code == 0 and "wrote" in err


def test_verbose_shows_the_log_of_the_library(monkeypatch, capsys, cloud_file, tmp_path):
    ply = write_cloud(PointCloud(np.random.default_rng(2).uniform(0, 5, (100, 3))), tmp_path / "c.ply")
    code, _, err = run(monkeypatch, capsys, "-v", "info", ply, "--json")
    assert code == 0 and "INFO" in err and "read" in err and "100 points" in err
    code, _, err = run(monkeypatch, capsys, "info", ply, "--json")
    assert code == 0 and err == ""


def test_prepare_reports_its_counts_as_json(monkeypatch, capsys, cloud_file, tmp_path):
    code, out, _ = run(monkeypatch, capsys, "prepare", cloud_file, "-o", tmp_path / "p.laz", "--spacing", "0.5", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["points_in"] == 3000
    assert summary["points_out"] <= summary["points_subsampled"] < 3000
    assert summary["out_path"] == str(tmp_path / "p.laz")


def test_synth_reports_what_it_wrote_as_json(monkeypatch, capsys, tmp_path):
    code, out, _ = run(monkeypatch, capsys, "synth", "skewed", "-o", tmp_path / "s", "--no-scan", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["scan"] is None and summary["templates"] > 0
    assert sum(summary["elements"].values()) == summary["meshes"]


def test_template_cut_reports_the_file_it_wrote_as_json(monkeypatch, capsys, tmp_path):
    import cv2

    image = np.zeros((40, 60, 3), np.uint8)
    image[10:20, 10:30] = (0, 0, 255)  # the element painted red
    cv2.imwrite(str(tmp_path / "section.png"), image)
    code, out, err = run(monkeypatch, capsys, "template", "cut", tmp_path / "section.png", "--rect", "5,5,30,20",
                         "--class", "pier", "--colour", "255,0,0", "-o", tmp_path / "templates", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert code == 0 and summary["template"] == "pier" and Path(summary["written"]).exists()


def test_a_progress_bar_is_drawn_on_a_terminal_and_not_with_quiet(cloud_file):
    hide_cursor = "\x1b[?25l"  # a live display starts with it
    code, shown = run_in_pty("info", str(cloud_file))
    assert code == 0 and "reading" in shown and hide_cursor in shown
    code, quiet = run_in_pty("-q", "info", str(cloud_file))
    assert code == 0 and "reading" not in quiet and hide_cursor not in quiet
    assert "pier" in quiet  # the table itself is stdout


def test_no_progress_bar_is_drawn_into_a_pipe(cloud_file):
    done = subprocess.run([sys.executable, "-m", "bridgetwin.cli", "info", str(cloud_file)], env=ENV,
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "" and "\x1b[" not in done.stdout and "pier" in done.stdout


def test_ctrl_c_exits_130_in_one_line(tmp_path):
    start = "import sys, bridgetwin.cli; print('ready', file=sys.stderr, flush=True); bridgetwin.cli.main()"
    proc = subprocess.Popen([sys.executable, "-c", start, "synth", "demo", "-o", str(tmp_path / "s")],
                            env={**ENV, "PYTHONFAULTHANDLER": "1"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline() == "ready\n"  # imports done
    time.sleep(1)  # inside the synthesis, which takes far longer
    # pressed again while it runs: a Ctrl-C that lands while a native library holds the
    # main thread was once lost under load (the synthesis then finished with exit 0)
    for _ in range(10):
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=2)
            break
        except subprocess.TimeoutExpired:
            continue
    else:
        proc.kill()
        _, err = proc.communicate()
    assert proc.returncode == EXIT_INTERRUPTED == 130, err[-4000:]
    assert err.strip().splitlines()[-1] == "bridgetwin: interrupted" and "Traceback" not in err


SLOW_IMPORT = """
import os, signal, time
os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while this module is being imported
time.sleep(0.2)
WHOLE = True
"""

AFTER_A_CUT_IMPORT = """
import sys, time
from bridgetwin.cli import _watch_interrupts
_watch_interrupts()
try:  # as trimesh imports its optional modules
    import slow_module
except BaseException:
    print("import cut short")
try:
    time.sleep(5)
except KeyboardInterrupt:
    print("interrupted after the import", slow_module.WHOLE)
"""


def test_a_ctrl_c_inside_an_import_is_raised_once_the_import_is_done(tmp_path):
    # an import cut short leaves half-initialised extension modules for a library that
    # catches BaseException and goes on: a segmentation fault instead of exit code 130
    (tmp_path / "slow_module.py").write_text(SLOW_IMPORT)
    done = subprocess.run([sys.executable, "-c", AFTER_A_CUT_IMPORT], capture_output=True, text=True,
                          env={**ENV, "PYTHONPATH": f"{SRC}{os.pathsep}{tmp_path}"}, timeout=60)
    assert done.stdout.splitlines() == ["interrupted after the import True"], done.stderr


WHILE_A_THREAD_IS_JOINED = """
import os, signal, threading, time
from bridgetwin.cli import _watch_interrupts
_watch_interrupts()
done = []
worker = threading.Thread(target=lambda: (time.sleep(1.0), done.append(True)), daemon=True)
worker.start()
threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
try:  # as scipy's KD-tree query waits for its worker threads
    worker.join()
    time.sleep(5)
except KeyboardInterrupt:
    print("interrupted after the worker ended", bool(done))
"""


def test_a_ctrl_c_while_a_worker_thread_is_joined_is_raised_once_it_has_ended():
    # unwinding while scipy's query threads still ran freed their arrays under them: a
    # segmentation fault instead of exit code 130
    done = subprocess.run([sys.executable, "-c", WHILE_A_THREAD_IS_JOINED], capture_output=True, text=True,
                          env={**ENV, "PYTHONPATH": str(SRC)}, timeout=60)
    assert done.stdout.splitlines() == ["interrupted after the worker ended True"], done.stderr


def test_an_error_after_ctrl_c_still_exits_130(monkeypatch, capsys):
    # a library that catches the KeyboardInterrupt and then fails otherwise (a module left
    # half imported): the run was interrupted, and says so in one line
    def pressed_then_broken(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            pass
        raise AttributeError("partially initialized module 'shapely' has no attribute 'lib'")

    monkeypatch.setattr("bridgetwin.cli.app", pressed_then_broken)
    monkeypatch.setattr(os, "_exit", lambda code: (_ for _ in ()).throw(SystemExit(code)))
    previous = signal.getsignal(signal.SIGINT)
    try:
        with pytest.raises(SystemExit) as leaving:
            main()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert leaving.value.code == EXIT_INTERRUPTED
    assert capsys.readouterr().err.strip().splitlines() == ["bridgetwin: interrupted"]


def test_convert_writes_the_same_cloud_in_the_format_of_the_extension(monkeypatch, capsys, cloud_file, tmp_path):
    from bridgetwin.io import read_cloud

    code, out, _ = run(monkeypatch, capsys, "convert", cloud_file, tmp_path / "cloud.ply", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["points"] == 3000
    before, after = read_cloud(cloud_file), read_cloud(tmp_path / "cloud.ply")
    np.testing.assert_array_equal(after.label, before.label)
    np.testing.assert_array_equal(after.intensity, before.intensity)
    assert after.classes == before.classes


def test_ctrl_c_caught_by_a_library_still_exits_130():
    """trimesh falls back on any exception, KeyboardInterrupt included: a press landing
    there was lost and the command finished with exit 0. The press is recorded."""
    start = "\n".join([
        "import os, signal, time, bridgetwin.cli",
        "def command_in_a_library_that_swallows_everything(**_):",
        "    try:",
        "        os.kill(os.getpid(), signal.SIGINT)",
        "        time.sleep(1)  # the handler runs here",
        "    except BaseException:",
        "        pass",
        "    return 0",
        "bridgetwin.cli.app = command_in_a_library_that_swallows_everything",
        "bridgetwin.cli.main()",
    ])
    done = subprocess.run([sys.executable, "-c", start], env=ENV, capture_output=True, text=True, timeout=60)
    assert done.returncode == EXIT_INTERRUPTED
    assert done.stderr.strip() == "bridgetwin: interrupted"
