"""Write to a temporary file beside the target and rename it into place on success, so a
failed run never leaves a half-written output."""

from __future__ import annotations

import contextlib
import os
import secrets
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
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
