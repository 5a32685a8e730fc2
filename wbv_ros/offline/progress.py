# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Progress bars (tqdm, on stderr) for long offline steps, and the closing "wrote ..." lines.

A bar is drawn only when stderr is a terminal, the command was not given ``--quiet``
(:func:`set_quiet`, called by the CLI) and this is the main process (worker processes of
``identify`` stay silent: their bars would tangle).
"""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path
import shutil
import sys
from typing import Any, Callable, Iterable, Iterator, Sequence, TypeVar

__all__ = ['bar', 'enabled', 'print_written', 'set_quiet', 'Steps', 'T']

T = TypeVar('T')
_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Switch every bar of this process off (``--quiet``) or back on."""
    global _QUIET
    _QUIET = bool(quiet)


def enabled() -> bool:
    """Tell whether a bar would be drawn: stderr a terminal, not quiet, main process."""
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):  # closed or replaced stream
        tty = False
    return tty and not _QUIET and multiprocessing.parent_process() is None


def _columns() -> int:
    """Width of the terminal on stderr (a terminal that reports 0 columns: $COLUMNS or 80)."""
    try:
        cols = os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError, AttributeError):
        cols = 0
    return cols or shutil.get_terminal_size((80, 24)).columns or 80


def _tqdm(total: float | None, desc: str, unit: str) -> Any:
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                ncols=_columns(), mininterval=0.2, disable=not enabled())


def bar(iterable: Iterable[T], desc: str, total: int | None = None,
        unit: str = 'it') -> Iterator[T]:
    """
    Iterate ``iterable`` with a bar (no overhead beyond the loop when bars are off).

    Parameters
    ----------
    iterable : iterable
        The work items.
    desc : str
        What is being done ("reading bags", "spectra", ...).
    total : int, optional
        Number of items (default ``len(iterable)`` when it has one).
    unit : str
        Unit of one item.
    """
    if not enabled():
        yield from iterable
        return
    if total is None and hasattr(iterable, '__len__'):
        total = len(iterable)  # type: ignore[arg-type]
    with _tqdm(total, desc, unit) as b:
        for item in iterable:
            yield item
            b.update(1)


class Steps:
    """
    A bar driven by a ``callback(done, total)``.

    For core loops whose length changes, like the multi-start fit; use as a context manager
    and pass :attr:`update` as the callback.
    """

    def __init__(self, desc: str, unit: str = 'it') -> None:
        self._bar = _tqdm(None, desc, unit) if enabled() else None

    def update(self, done: int, total: int) -> None:
        """Show ``done`` of ``total`` steps."""
        if self._bar is not None:
            self._bar.total = total
            self._bar.n = done
            self._bar.refresh()

    @property
    def callback(self) -> Callable[[int, int], None] | None:
        """:meth:`update` when a bar is drawn, else None (the core loop skips the call)."""
        return self.update if self._bar is not None else None

    def __enter__(self) -> 'Steps':
        """Return the bar itself."""
        return self

    def __exit__(self, *exc: Any) -> None:
        """Close the bar (an exception passes through)."""
        if self._bar is not None:
            self._bar.close()


def print_written(paths: Sequence[Path | str | None], quiet: bool = False) -> None:
    """
    End a command with the paths it wrote (``wrote PATH``, one per line; ``-`` is stdout).

    A report directory is given by its ``index.html``; the line then says how many files
    the directory holds.
    """
    if quiet:
        return
    for p in paths:
        if p is None or str(p) == '-':
            continue
        p = Path(p)
        if p.is_dir():
            n = sum(1 for q in p.iterdir() if q.is_file() and not q.name.startswith('.'))
            print(f'wrote {p / "index.html"} (report: {n} files in {p})')
        else:
            print(f'wrote {p}')
