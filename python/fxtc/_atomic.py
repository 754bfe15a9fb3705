"""Atomic output files: written under a fresh temporary name, then renamed into place.

Every file that ``fxtc`` writes for a command (``metrics.json``, ``{name}.npz``,
``manifest.json``, ``blocks/block_*.parquet``, ``runs.parquet``, ``runs.csv``, ...) goes
through :func:`atomic_path`: the data are written to a temporary file created exclusively
(:func:`tempfile.mkstemp`, ``O_CREAT | O_EXCL`` with a random name, so a symbolic link placed
beforehand is never followed) in the target's own directory, and :func:`os.replace` then
renames it over the target in one step. A failed write (a full disk, an error of the
writer, Ctrl-C) removes the temporary file and leaves the previous file, or nothing.

:func:`output_name` checks a name that becomes a file name inside an output directory.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from fxtc.errors import ConfigError

__all__ = ["atomic_path", "output_name", "write_bytes", "write_text", "write_with"]


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a fresh temporary path beside ``path``; on success rename it to ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file to write. Its directory must exist.

    Yields
    ------
    pathlib.Path
        An empty file created exclusively in the same directory, with the same suffix (a
        writer that appends a suffix, as :func:`numpy.savez` does, finds it already there).

    Raises
    ------
    OSError
        If the temporary file cannot be created or the rename fails; the temporary file
        is then removed and ``path`` is untouched.
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    data : bytes
        Its content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        with tmp.open("wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    text : str
        Its content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_bytes(path, text.encode("utf-8"))


def write_with(path: str | Path, writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp)`` on a temporary path, then rename it to ``path`` atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    writer : callable
        Writes the whole file to the path it is given.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def output_name(name: object, field: str) -> str:
    """Return ``name`` if it is usable as a file name inside an output directory.

    Parameters
    ----------
    name : object
        The name (e.g. a scenario's ``name``).
    field : str
        The field, for the message.

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``name`` is not a non-empty string, is ``"."`` or ``".."``, or holds a slash,
        a backslash, a NUL or another control character.
    """
    if (
        not isinstance(name, str)
        or name in ("", ".", "..")
        or any(c in name for c in "/\\")
        or any(ord(c) < 32 or ord(c) == 127 for c in name)
    ):
        raise ConfigError(
            f"{field} = {name!r:.60}: must be a file name (not empty, '.' or '..', "
            "no '/', '\\' or control character)",
            field=field,
        )
    return name
