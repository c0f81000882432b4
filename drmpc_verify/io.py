"""The input/output layer of every command: checked paths, decoded inputs, atomic writes.

Every command follows the same three steps, so that bad input never costs a computation
and never leaves a file behind:

1. *Check* every output before any work: :func:`check_output_file` and
   :func:`check_output_dir` refuse a path that is a directory (or a file where a folder
   is wanted), whose folder is a file, or whose folder cannot be written (probed by
   creating and removing a temporary entry), with a one-line :class:`~drmpc_verify.errors.PathError`.
2. *Read* inputs through :func:`read_bytes`, :func:`read_text` and :func:`read_toml`
   (``-`` is standard input): a missing or unreadable file, bytes that are not UTF-8 and
   TOML that does not parse are :class:`~drmpc_verify.errors.PathError` too.
3. *Write* all outputs of the command together with :func:`write_files`: each to a
   temporary file in its folder, then renamed over the target once every temporary is
   complete; when one fails, the temporaries (and the folders this call created) are
   removed and no target is touched.

Missing parent folders of an output are created at write time (as before), never at
check time.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drmpc_verify.errors import PathError

__all__ = [
    "STDIO",
    "check_output_file",
    "check_output_dir",
    "check_input_file",
    "read_bytes",
    "read_text",
    "read_toml",
    "write_files",
    "atomic_write_text",
    "atomic_write_bytes",
]

#: The name that means standard input (for inputs) or standard output (for outputs).
STDIO = "-"


def _path(value: Any, option: str) -> Path:
    s = os.fspath(value) if isinstance(value, os.PathLike) else value
    if not isinstance(s, str) or not s.strip():
        raise PathError(option, value, "a non-empty path")
    if "\0" in s:
        raise PathError(option, value, "a path without NUL characters")
    return Path(s)


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _nearest_existing(p: Path, option: str, value: Any) -> Path:
    """The closest ancestor of ``p`` that exists; it must be a directory."""
    a = p.absolute().parent
    try:
        while not a.exists():
            if a.parent == a:
                break
            a = a.parent
        if not a.is_dir():
            raise PathError(option, value, f"a path inside a folder ({str(a)!r} is a file)")
    except OSError as exc:
        raise PathError(option, value, f"a usable path ({_reason(exc)})") from None
    return a


def _probe(folder: Path, option: str, value: Any, *, mkdir: bool) -> None:
    """Create and remove a temporary entry in ``folder``: the definitive writability test."""
    try:
        if mkdir:
            os.rmdir(tempfile.mkdtemp(prefix=".drmpc-probe.", dir=folder))
        else:
            fd, tmp = tempfile.mkstemp(prefix=".drmpc-probe.", dir=folder)
            os.close(fd)
            os.unlink(tmp)
    except OSError as exc:
        raise PathError(
            option, value, f"a path in a writable folder ({str(folder)!r}: {_reason(exc)})"
        ) from None


def check_output_file(
    value: Any,
    option: str,
    *,
    suffixes: Sequence[str] = (),
    stdout_ok: bool = False,
) -> Path | None:
    """Check an output file path before any work is done.

    Parameters
    ----------
    value : str, PathLike or None
        The path given on the command line; ``None`` (not given) is returned as ``None``.
    option : str
        The option that named it (``"--output"``), for the message.
    suffixes : sequence of str, optional
        Accepted suffixes, lower case with the dot (``(".npz",)``); empty: any.
    stdout_ok : bool
        Whether ``-`` (standard output) is accepted; it is returned as ``None``.

    Returns
    -------
    Path or None

    Raises
    ------
    PathError
        The path is a directory or a special file, its folder is a file or is not
        writable, or the suffix is wrong.
    """
    if value is None:
        return None
    if value == STDIO:
        if stdout_ok:
            return None
        raise PathError(option, value, "a file name (standard output is not accepted here)")
    p = _path(value, option)
    if suffixes and p.suffix.lower() not in suffixes:
        raise PathError(option, value, f"a file name ending in {' or '.join(suffixes)}")
    try:
        if p.is_dir():
            raise PathError(option, value, "a file name (it is a directory)")
        if (p.exists() or p.is_symlink()) and not p.is_file():
            raise PathError(option, value, "a regular file or a new name (it is a special file)")
    except OSError as exc:
        raise PathError(option, value, f"a usable file name ({_reason(exc)})") from None
    folder = _nearest_existing(p, option, value)
    _probe(folder, option, value, mkdir=folder != p.absolute().parent)
    return p


def check_output_dir(value: Any, option: str) -> Path:
    """Check an output folder (existing, or creatable) before any work is done.

    Parameters
    ----------
    value : str or PathLike
        The folder given on the command line.
    option : str
        The option that named it (``"--out"``), for the message.

    Returns
    -------
    Path
        The folder (it may not exist yet: the writer creates it).

    Raises
    ------
    PathError
        A file of that name exists, an ancestor is a file, or nothing can be written there.
    """
    p = _path(value, option)
    try:
        exists = p.exists()
        if exists and not p.is_dir():
            raise PathError(option, value, "a folder (a file of that name exists)")
    except OSError as exc:
        raise PathError(option, value, f"a usable folder name ({_reason(exc)})") from None
    if exists:
        _probe(p, option, value, mkdir=False)
    else:
        _probe(_nearest_existing(p, option, value), option, value, mkdir=True)
    return p


def check_input_file(value: Any, option: str, what: str = "file") -> Path:
    """Check that an input is an existing, readable regular file.

    Parameters
    ----------
    value : str or PathLike
        The path given on the command line.
    option : str
        The option or argument that named it, for the message.
    what : str
        What the file is, for the message (``"simulation result"``).

    Returns
    -------
    Path
        The file.

    Raises
    ------
    PathError
        Missing, a directory, or not readable.
    """
    p = _path(value, option)
    try:
        if p.is_dir():
            raise PathError(option, value, f"a {what} (it is a directory)")
        if not p.exists():
            raise PathError(option, value, f"an existing {what} (no such file)")
        if not os.access(p, os.R_OK):
            raise PathError(option, value, f"a readable {what} (permission denied)")
    except OSError as exc:
        raise PathError(option, value, f"a readable {what} ({_reason(exc)})") from None
    return p


def read_bytes(value: Any, option: str, what: str = "file") -> bytes:
    """The bytes of a file, or of standard input for ``-``.

    Parameters
    ----------
    value : str or PathLike
        The path, or ``"-"`` for standard input.
    option : str
        The option or argument that named it, for the message.
    what : str
        What the file is, for the message.

    Raises
    ------
    PathError
        The file cannot be read (the OS error is named).
    """
    if value == STDIO:
        try:
            return sys.stdin.buffer.read()
        except (OSError, AttributeError, ValueError) as exc:
            raise PathError(option, value, f"a readable standard input ({exc})") from None
    p = _path(value, option)
    try:
        return p.read_bytes()
    except IsADirectoryError:
        raise PathError(option, value, f"a {what} (it is a directory)") from None
    except OSError as exc:
        raise PathError(option, value, f"a readable {what} ({_reason(exc)})") from None


def read_text(value: Any, option: str, what: str = "file") -> str:
    """A UTF-8 text file (or standard input for ``-``) as ``str``.

    Parameters
    ----------
    value, option, what
        As for :func:`read_bytes`.

    Raises
    ------
    PathError
        The file cannot be read, or its bytes are not UTF-8 (the first bad byte is named).
    """
    data = read_bytes(value, option, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PathError(option, value, f"UTF-8 text (byte {exc.start}: {exc.reason})") from None


def read_toml(value: Any, option: str, what: str = "file") -> tuple[dict[str, Any], str]:
    """A TOML file (or standard input for ``-``): ``(table, source text)``.

    :func:`read_text` (same ``value``, ``option``, ``what``, same errors), then parsed:
    a :class:`PathError` also when the text is not valid TOML (line and column named).
    """
    text = read_text(value, option, what)
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise PathError(option, value, f"valid TOML ({exc})") from None
    except RecursionError:
        raise PathError(option, value, "valid TOML nested less deeply") from None


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def write_files(items: Sequence[tuple[str | Path, bytes | str]], option: str = "output") -> None:
    """Write several files atomically, all or nothing.

    Every file is first written completely to a temporary file in its own folder
    (missing folders are created); only when all of them are complete are they renamed
    over their targets. If anything fails before the renames, the temporaries and the
    folders created here are removed and no target is changed.

    Parameters
    ----------
    items : sequence of (path, bytes or str)
        The files and their contents (``str`` is written as UTF-8).
    option : str
        Named in the message when a write fails.

    Raises
    ------
    PathError
        A file could not be written (the OS error is named).
    """
    created: list[Path] = []
    temps: list[tuple[str, Path]] = []
    mode = 0o666 & ~_umask()
    current: Path | None = None
    try:
        for path, data in items:
            current = p = Path(path)
            missing = []
            a = p.parent
            while not a.exists():
                missing.append(a)
                a = a.parent
            for m in reversed(missing):
                m.mkdir()
                created.append(m)
            fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
            temps.append((tmp, p))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            # mkstemp creates 0600; give the file the permissions a plain open() would have
            os.chmod(tmp, mode)
        for tmp, p in temps:
            current = p
            os.replace(tmp, p)
    except OSError as exc:
        for tmp, _ in temps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        for m in reversed(created):
            with contextlib.suppress(OSError):
                m.rmdir()
        raise PathError(
            option, str(current), f"a file that can be written ({_reason(exc)})"
        ) from None
    except BaseException:
        for tmp, _ in temps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``
    (:func:`write_files` of one file)."""
    write_files([(path, data)])


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`atomic_write_bytes`."""
    write_files([(path, text)])
