"""Write to a temporary file beside the target and rename it into place on success, so a
failed run never leaves a half-written output."""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path


def _create_unique(folder: Path, stem: str, suffix: str) -> Path:
    """Create an empty, new file ``.<stem>.<random><suffix>`` in ``folder``; unlike
    ``tempfile.mkstemp`` (always 0600) it gets the usual permissions of the umask."""
    while True:
        path = folder / f".{stem}.{secrets.token_hex(6)}{suffix}"
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return path


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in ``target``'s folder; rename it to ``target`` on success.

    The temporary name keeps ``target``'s suffix, so libraries that pick a format from the
    extension (laspy, trimesh) still work. On any exception the temporary file is removed.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _create_unique(target.parent, target.stem, target.suffix or ".tmp")
    try:
        yield tmp
        _fsync_file(tmp)
        tmp.replace(target)
        _fsync_folder(target.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fsync_file(path: Path) -> None:
    """Flush ``path``'s data to disk, so the rename never publishes an empty file after a
    power cut."""
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())


def _fsync_folder(folder: Path) -> None:
    """Flush the folder entry of a rename to disk (a no-op where folders cannot be opened)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass  # some file systems refuse fsync on folders; the rename itself is atomic
    finally:
        os.close(descriptor)


#: a temporary name made by :func:`atomic_path` (and whatever a writer adds to it, such as
#: IfcOpenShell's ``.N.tmp``): ``.<stem>.<12 hex><suffix>...``
_TEMPORARY = re.compile(r"\.(?P<stem>.+)\.[0-9a-f]{12}(\..*)?")


def temporary_name_of(name: str) -> str | None:
    """The stem of the target a leftover temporary file or folder was written for, or None
    when ``name`` is not one of ours."""
    tiles = _TILES.fullmatch(name)
    if tiles:
        return tiles.group("stem")
    match = _TEMPORARY.fullmatch(name)
    return match.group("stem") if match else None


#: the tile folder of a streamed prepare: ``.<stem>.tiles-<random>``
_TILES = re.compile(r"\.(?P<stem>.+)\.tiles-[A-Za-z0-9_]+")


def tiles_prefix(target: str | Path) -> str:
    """The prefix of the temporary tile folder made for writing ``target``."""
    return f".{Path(target).stem}.tiles-"


def remove_leftovers(folder: str | Path, stem: str | None = None) -> list[Path]:
    """Remove temporary files and tile folders that a killed run left in ``folder`` and
    its subfolders (only those in ``folder`` written for target ``stem`` when it is
    given). Call it only while holding the :func:`bridgetwin.io.lock.output_lock` of the
    folder (or of the target). Returns what was removed."""
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for path in sorted(folder.iterdir()):
        owner = temporary_name_of(path.name)
        if owner is None:
            if stem is None and path.is_dir() and not path.is_symlink():
                removed += remove_leftovers(path)
            continue
        if stem is not None and owner != stem:
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        removed.append(path)
    return removed
