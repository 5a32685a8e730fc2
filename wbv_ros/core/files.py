# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Safe output files: checked before anything is written, replaced atomically, never destructive.

An output path may be a new path or an existing regular file. A device (``/dev/null``,
``/dev/full``), a FIFO, a socket, a directory or a symbolic link given as an output file is
refused: ``os.replace`` would put a regular file in its place (as root, destroying the device).
Files are written to a temporary file beside the target and renamed into place, with the
mode a plain ``open()`` would give (0666 minus the umask), so a failed write leaves what was
there before.
"""

from __future__ import annotations

import os
from pathlib import Path
import stat
import tempfile
from typing import Callable, Iterable

from wbv_ros.core.errors import OutputError

__all__ = ['atomic_write', 'atomic_write_text', 'check_output_dir', 'check_output_file',
           'check_outputs']

_KINDS = ((stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
          (stat.S_ISFIFO, 'a FIFO'), (stat.S_ISSOCK, 'a socket'), (stat.S_ISDIR, 'a directory'))


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return 'not a regular file'


def _check_parent(path: Path) -> None:
    """The nearest existing ancestor of ``path`` must be a writable directory."""
    parent = path.parent
    while not parent.exists() and not parent.is_symlink():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f'{path}: {parent} is not a directory')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f'{path}: directory {parent} is not writable')


def check_output_file(path: str | os.PathLike[str]) -> Path:
    """
    Check that ``path`` can be written as a new or replaced regular file; return it.

    Raises
    ------
    OutputError
        Empty path, a symlink, an existing non-regular file, a parent that is not a
        (writable) directory, or an existing file that is not writable.
    """
    if str(path) == '':
        raise OutputError('output path is empty')
    p = Path(path)
    if p.is_symlink():
        raise OutputError(f'{p} is a symbolic link: give the path of the file itself')
    if p.exists():
        mode = p.stat().st_mode
        if not stat.S_ISREG(mode):
            raise OutputError(f'{p} is {_kind(mode)}, not a regular file: refusing to replace it')
        if not os.access(p, os.W_OK):
            raise OutputError(f'{p} is not writable')
    _check_parent(p)
    return p


def check_output_dir(path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` is, or can be created as, a writable directory; return it."""
    if str(path) == '':
        raise OutputError('output directory is empty')
    p = Path(path)
    if p.is_symlink() and not p.is_dir():
        raise OutputError(f'{p} is a symbolic link that does not lead to a directory')
    if p.exists():
        if not p.is_dir():
            raise OutputError(f'{p} exists and is not a directory')
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f'directory {p} is not writable')
        return p
    _check_parent(p)
    return p


def check_outputs(files: Iterable[str | os.PathLike[str] | None] = (),
                  dirs: Iterable[str | os.PathLike[str] | None] = ()) -> None:
    """Check every output of a command before any is written (``None`` and ``-`` skipped)."""
    for f in files:
        if f is not None and str(f) != '-':
            check_output_file(f)
    for d in dirs:
        if d is not None:
            check_output_dir(d)


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """
    Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    Raises
    ------
    OutputError
        The path is refused by :func:`check_output_file`, or writing fails (disk full,
        permissions); the temporary file is removed and ``path`` is left as it was.
    """
    p = check_output_file(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f'.{p.name}.', suffix='.tmp', dir=p.parent)
    except OSError as err:
        raise OutputError(f'{p}: {err.strerror or err}') from None
    os.close(fd)
    umask = os.umask(0o022)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
        write(Path(tmp))
        os.replace(tmp, p)
    except OSError as err:
        raise OutputError(f'{p}: {err.strerror or err}') from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) atomically to ``path``; see :func:`atomic_write`."""
    return atomic_write(path, lambda p: p.write_text(text, encoding='utf-8'))
