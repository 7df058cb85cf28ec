"""One run at a time per output: a second run writing the same folder or file is refused
with a clear message instead of mixing its files with the first's."""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from bridgetwin.core.errors import OutputBusyError, ParameterError
from bridgetwin.io.atomic import remove_leftovers

FOLDER_LOCK = ".bridgetwin.lock"


@contextlib.contextmanager
def output_lock(target: str | Path, folder: bool) -> Iterator[None]:
    """Hold an exclusive lock on the output ``target`` while writing it.

    folder : True when ``target`` is an output folder (locked as a whole, by
        ``.bridgetwin.lock`` inside it); False for one output file (locked by
        ``.<name>.lock`` beside it)
    Once the lock is held, temporary files that an earlier, killed run left for this
    output are removed. The lock is the operating system's (``flock``): it goes with the
    process, so a killed run never leaves a folder locked.
    """
    target = Path(target)
    where = target if folder else target.parent
    if folder and target.exists() and not target.is_dir():
        raise ParameterError(f"{target}: is a file, not an output folder; give a folder")
    if not folder and target.is_dir():
        raise ParameterError(f"{target}: is a folder, not an output file; give a file name")
    try:
        where.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError(f"{where}: cannot create the output folder ({error.strerror}); choose another") from None
    lock_path = where / (FOLDER_LOCK if folder else f".{target.name}.lock")
    try:
        descriptor = _acquire(lock_path, target, "folder" if folder else "file")
    except OSError as error:
        raise ParameterError(f"{target}: cannot write here ({error.strerror}); choose another output") from None
    try:
        remove_leftovers(where, None if folder else target.stem)
        yield
    finally:
        lock_path.unlink(missing_ok=True)  # before the release: a waiting run then makes a new one
        os.close(descriptor)  # closing releases the flock


def _acquire(lock_path: Path, target: Path, kind: str) -> int:
    """An open descriptor of ``lock_path`` holding its exclusive flock."""
    while True:
        descriptor = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 32, 0).decode(errors="replace").strip() or "?"
            os.close(descriptor)
            raise OutputBusyError(
                f"{target}: another bridgetwin run (process {holder}) is writing this {kind}; "
                "wait for it to finish or choose another output"
            ) from None
        try:
            same = os.fstat(descriptor).st_ino == os.stat(lock_path).st_ino
        except FileNotFoundError:
            same = False
        if same:  # else the holder removed it between our open and our flock: try again
            os.ftruncate(descriptor, 0)
            os.pwrite(descriptor, str(os.getpid()).encode(), 0)
            return descriptor
        os.close(descriptor)
