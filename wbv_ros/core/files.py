# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Safe output files: checked before anything is written, replaced atomically, never destructive.

An output path may be a new path or an existing regular file. A device (``/dev/null``,
``/dev/full``), a FIFO, a socket, a directory or a symbolic link given as an output file is
refused: ``os.replace`` would put a regular file in its place (as root, destroying the device).
Files are written to a temporary file beside the target and renamed into place, with the
mode a plain ``open()`` would give (0666 minus the umask), so a failed write leaves what was
there before. :func:`json_safe` is the one NaN → ``null`` conversion of the JSON outputs.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import stat
import tempfile
from typing import Any, Callable, Iterable

import numpy as np

from wbv_ros.core.errors import ConfigError, OutputError

__all__ = ['atomic_write', 'atomic_write_text', 'check_output_dir', 'check_output_file',
           'check_outputs', 'json_safe', 'read_yaml']

_KINDS = ((stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
          (stat.S_ISFIFO, 'a FIFO'), (stat.S_ISSOCK, 'a socket'), (stat.S_ISDIR, 'a directory'))


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return 'not a regular file'


def _check_parent(path: Path) -> None:
    """Check that the nearest existing ancestor of ``path`` is a writable directory."""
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


def json_safe(obj: Any) -> Any:
    """
    ``obj`` as plain JSON values: every NaN or infinity becomes None (JSON has no NaN).

    Dicts (keys as ``str``), lists, tuples and numpy arrays recursively; numpy scalars become
    the Python bool, int or float of the same value; anything else is returned as it is.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in 'biu' or (obj.dtype.kind == 'f' and np.all(np.isfinite(obj))):
            return obj.tolist()  # the usual case: no element-wise Python
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    return obj


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object],
                 durable: bool = False) -> Path:
    """
    Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    The file gets the mode a plain ``open()`` would give (0666 minus the umask), not
    ``mkstemp``'s 0600. ``durable`` also flushes the file to the disk before the rename (a
    record that must survive a power cut, e.g. the comfort node's exposure state).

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
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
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


# Bounds of a YAML input (parameter and model files are a few kB; a bag's metadata less).
YAML_MAX_BYTES = 16 * 1024 * 1024
YAML_MAX_DEPTH = 64
YAML_MAX_NODES = 2_000_000


def read_yaml(path: str | os.PathLike[str], max_bytes: int = YAML_MAX_BYTES,
              max_depth: int = YAML_MAX_DEPTH, max_nodes: int = YAML_MAX_NODES) -> object:
    """
    Read one YAML document safely: size, nesting depth and alias expansion bounded.

    Uses libyaml's ``CSafeLoader`` when PyYAML has it (a 4 MB matrix loads in well under a
    second instead of a minute), only the safe tags (no ``!!python``), UTF-8 only.

    Raises
    ------
    ConfigError
        Unreadable, too large, not UTF-8, not YAML, nested deeper than ``max_depth`` or more
        than ``max_nodes`` nodes once aliases are expanded (a "billion laughs" file); the
        message starts with the path.
    """
    import yaml
    loader_cls = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    try:
        with open(path, 'rb') as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as err:
        raise ConfigError(f'{path}: cannot read: {err.strerror or err}') from None
    if len(raw) > max_bytes:
        raise ConfigError(f'{path}: larger than {max_bytes // 1024 // 1024} MB: not a '
                          'parameter or model file')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as err:
        raise ConfigError(f'{path}: not UTF-8 text (byte {err.start})') from None
    depth = _flow_depth(text)
    if depth > max_depth:
        raise ConfigError(f'{path}: nested {depth} levels deep (more than {max_depth})')
    loader = loader_cls(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_nodes(node, max_depth, max_nodes, str(path))
        return loader.construct_document(node)
    except yaml.YAMLError as err:
        first = str(err).strip().splitlines()
        raise ConfigError(f'{path}: not valid YAML: {" ".join(first[:3])}') from None
    except RecursionError:
        raise ConfigError(f'{path}: nested too deeply') from None
    finally:
        loader.dispose()


def _flow_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` (an upper bound of flow nesting; quotes not parsed)."""
    depth = best = 0
    for ch in text:
        if ch in '[{':
            depth += 1
            if depth > best:
                best = depth
        elif ch in ']}':
            depth = max(depth - 1, 0)
    return best


def _check_nodes(root: object, max_depth: int, max_nodes: int, where: str) -> None:
    """Depth and expanded node count of a composed YAML tree, without recursion."""
    import yaml
    stack = [(root, 1)]
    count = 0
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > max_nodes:
            raise ConfigError(f'{where}: more than {max_nodes} YAML nodes once aliases are '
                              'expanded')
        if depth > max_depth:
            raise ConfigError(f'{where}: nested more than {max_depth} levels deep')
        if isinstance(node, yaml.SequenceNode):
            stack.extend((v, depth + 1) for v in node.value)
        elif isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                stack.append((k, depth + 1))
                stack.append((v, depth + 1))
