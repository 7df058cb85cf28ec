"""Outputs survive a kill and refuse a second writer: atomic writes, leftovers of a killed
run removed by the next one, one run per output folder or file."""

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from bridgetwin.core.errors import OutputBusyError
from bridgetwin.io.atomic import atomic_path, remove_leftovers, temporary_name_of, tiles_prefix
from bridgetwin.io.lock import output_lock

HOLD = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from bridgetwin.io.lock import output_lock
    with output_lock(Path(sys.argv[1]), folder=sys.argv[2] == "folder"):
        print("locked", flush=True)
        time.sleep(60)
    """
)


def _hold(target, kind):
    """A second process holding the lock on ``target`` until it is killed."""
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(target), kind], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_a_second_run_on_a_locked_folder_is_refused_and_may_go_on_once_the_first_is_killed(tmp_path):
    out = tmp_path / "out"
    holder = _hold(out, "folder")
    try:
        with pytest.raises(OutputBusyError, match=f"process {holder.pid}.*writing this folder"):
            with output_lock(out, folder=True):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with output_lock(out, folder=True):  # the kernel dropped the dead run's lock
        assert (out / ".bridgetwin.lock").is_file()
    assert not (out / ".bridgetwin.lock").exists()


def test_a_locked_file_leaves_its_neighbours_free(tmp_path):
    holder = _hold(tmp_path / "a.laz", "file")
    try:
        with output_lock(tmp_path / "b.laz", folder=False):
            pass
        with pytest.raises(OutputBusyError, match="a.laz"):
            with output_lock(tmp_path / "a.laz", folder=False):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()


KILLED_WRITE = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from bridgetwin.io.atomic import atomic_path
    with atomic_path(Path(sys.argv[1])) as tmp:
        tmp.write_bytes(b"half")
        os.kill(os.getpid(), signal.SIGKILL)
    """
)


def test_a_write_killed_midway_leaves_no_target_and_the_next_run_removes_its_temporary(tmp_path):
    target = tmp_path / "meshes" / "pier_1.ply"
    target.parent.mkdir()
    (target.parent / "keep.txt").write_text("a user's file")
    done = subprocess.run([sys.executable, "-c", KILLED_WRITE, str(target)])
    assert done.returncode == -signal.SIGKILL
    leftovers = [p for p in target.parent.iterdir() if p.name.startswith(".pier_1.")]
    assert len(leftovers) == 1 and not target.exists()
    with output_lock(target.parent, folder=True):
        pass
    assert sorted(p.name for p in target.parent.iterdir()) == ["keep.txt"]


def test_leftovers_are_told_by_their_target_and_only_ours_are_removed(tmp_path):
    assert temporary_name_of(".bridge.0123456789ab.ifc") == "bridge"
    assert temporary_name_of(".bridge.0123456789ab.ifc.0.tmp") == "bridge"
    assert temporary_name_of(f"{tiles_prefix('prepared.laz')}k2j_3x") == "prepared"
    assert temporary_name_of(".bridgetwin.lock") is None and temporary_name_of("bridge.ifc") is None
    (tmp_path / ".bridge.0123456789ab.ifc").write_text("x")
    (tmp_path / ".prepared.0123456789ab.laz").write_text("x")
    (tmp_path / f"{tiles_prefix('prepared.laz')}abc").mkdir()
    (tmp_path / ".config").write_text("not ours")
    removed = remove_leftovers(tmp_path, "prepared")
    assert sorted(p.name for p in removed) == [".prepared.0123456789ab.laz", ".prepared.tiles-abc"]
    assert (tmp_path / ".bridge.0123456789ab.ifc").exists() and (tmp_path / ".config").exists()


def test_an_atomic_write_publishes_the_whole_file_or_nothing(tmp_path):
    target = tmp_path / "state.json"
    with atomic_path(target) as tmp:
        tmp.write_text("{}")
    assert target.read_text() == "{}"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("{half")
            raise RuntimeError("killed")
    assert target.read_text() == "{}" and os.listdir(tmp_path) == ["state.json"]
