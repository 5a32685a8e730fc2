# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The exposure record of a shift: partial exposures per location, kept in a JSON file.

A comfort meter restarts its filters whenever the process restarts, but a worker's daily
exposure does not: ISO 2631-1 (Annex B) and Directive 2002/44/EC combine the partial exposures
of a day, ``A(8) = sqrt(sum(a_i**2 T_i) / 8 h)`` and ``VDV = (sum VDV_i**4)**0.25``
(:func:`wbv_ros.core.comfort.combine_metrics`). The record keeps each finished part's primary
values (duration, per-axis a_w, VDV, peak, MTVV, MSDV, overload) - everything the
combination needs - so a restarted node continues the day.

File (schema ``wbv_ros.exposure_record/1``)::

    {"schema": "wbv_ros.exposure_record/1", "written_unix_s": 1765971234.5,
     "locations": {"platform": [{"fs_hz": 200.0, "duration_s": 3600.0,
                                 "a_w": [x, y, z], "vdv": [...], "peak": [...],
                                 "mtvv": [...], "msdv": null, "overload": [false, ...],
                                 "bandwidth_hz": 80.0, "reduced_bandwidth": false,
                                 "weightings": ["Wd", "Wd", "Wk"],
                                 "k_health": [1.4, 1.4, 1.0]}, ...]}}

It is written atomically (a temporary file in the same directory, then ``os.replace``), so a
crash leaves the old or the new record, never half of one. Reading validates every field:
a record that does not parse or holds a wrong value raises :class:`RecordError` (the node
reports it and starts afresh; it never crashes on it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from wbv_ros.core.comfort import ComfortMetrics, LocationPreset, metrics_from_values
from wbv_ros.core.errors import DataError
from wbv_ros.core.files import atomic_write

__all__ = ['parse_part', 'part_dict', 'read_record', 'record_doc', 'RecordError', 'SCHEMA',
           'write_record']

SCHEMA = 'wbv_ros.exposure_record/1'


class RecordError(DataError):
    """An exposure record that cannot be used (unreadable, corrupt, wrong schema)."""


def part_dict(m: ComfortMetrics) -> dict[str, Any]:
    """
    Build the record entry of one partial exposure.

    Parameters
    ----------
    m : ComfortMetrics
        Metrics of the part (a meter snapshot or a combination).

    Returns
    -------
    dict
        Plain JSON values.
    """
    return {'fs_hz': m.fs, 'duration_s': m.duration_s, 'a_w': list(m.a_w),
            'vdv': list(m.vdv), 'peak': list(m.peak), 'mtvv': list(m.mtvv), 'msdv': m.msdv,
            'overload': [bool(o) for o in m.overload], 'bandwidth_hz': m.bandwidth_hz,
            'reduced_bandwidth': bool(m.reduced_bandwidth), 'parts': m.parts,
            'weightings': list(m.preset.weightings),
            'k_health': None if m.preset.k_health is None else list(m.preset.k_health)}


def record_doc(parts: Mapping[str, Sequence[ComfortMetrics]], written_unix_s: float
               ) -> dict[str, Any]:
    """
    Build the record document.

    Parameters
    ----------
    parts : mapping
        Location -> its partial exposures, oldest first.
    written_unix_s : float
        Wall-clock time of writing [s since the epoch].

    Returns
    -------
    dict
    """
    return {'schema': SCHEMA, 'written_unix_s': float(written_unix_s),
            'locations': {k: [part_dict(m) for m in v] for k, v in parts.items() if v}}


def write_record(path: Path, doc: Mapping[str, Any]) -> None:
    """
    Write a record atomically (temporary file + ``os.replace``).

    Parameters
    ----------
    path : Path
        Record file; its directory is created.
    doc : mapping
        :func:`record_doc`.

    Raises
    ------
    OSError
        The file cannot be written (the old record stays).
    """
    text = json.dumps(doc, allow_nan=False)
    # The shared atomic write: the user's umask (not mkstemp's 0600), flushed to the disk.
    atomic_write(path, lambda p: p.write_text(text, encoding='utf-8'), durable=True)


def _num(v: Any, what: str, minimum: float = 0.0) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v < minimum:
        raise RecordError(f'{what}={v!r} is not a finite number >= {minimum:g}')
    return float(v)


def _triple(v: Any, what: str) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) != 3:
        raise RecordError(f'{what}={v!r} is not a list of 3 numbers')
    a, b, c = (_num(x, what) for x in v)
    return (a, b, c)


def parse_part(d: Any, p: LocationPreset, what: str) -> ComfortMetrics:
    """
    One validated partial exposure.

    Parameters
    ----------
    d : object
        The entry read from the file.
    p : LocationPreset
        The location's current preset; the entry must have its weightings and factors.
    what : str
        Name for messages.

    Returns
    -------
    ComfortMetrics

    Raises
    ------
    RecordError
        A missing or wrong field, or another preset.
    """
    if not isinstance(d, dict):
        raise RecordError(f'{what} is not a mapping')
    try:
        if list(d['weightings']) != list(p.weightings) or (
                d['k_health'] != (None if p.k_health is None else list(p.k_health))):
            raise RecordError(f'{what} was metered with weightings {d["weightings"]} and '
                              f'health factors {d["k_health"]}, not the current '
                              f'{list(p.weightings)} / {p.k_health}')
        fs = _num(d['fs_hz'], f'{what}.fs_hz', 1e-9)
        duration = _num(d['duration_s'], f'{what}.duration_s')
        msdv = None if d['msdv'] is None else _num(d['msdv'], f'{what}.msdv')
        over = d['overload']
        if not (isinstance(over, list) and len(over) == 3
                and all(isinstance(o, bool) for o in over)):
            raise RecordError(f'{what}.overload={over!r} is not 3 booleans')
        parts = d.get('parts', 1)
        if isinstance(parts, bool) or not isinstance(parts, int) or parts < 1:
            raise RecordError(f'{what}.parts={parts!r} is not a positive integer')
        return metrics_from_values(
            p, fs, duration, _triple(d['a_w'], f'{what}.a_w'), _triple(d['vdv'], f'{what}.vdv'),
            _triple(d['peak'], f'{what}.peak'), _triple(d['mtvv'], f'{what}.mtvv'),
            msdv_=msdv, bandwidth=(_num(d['bandwidth_hz'], f'{what}.bandwidth_hz'),
                                   bool(d['reduced_bandwidth'])),
            overload=over, parts=parts)
    except (KeyError, TypeError) as err:
        raise RecordError(f'{what}: missing or wrong field ({err})') from None


def read_record(path: Path, preset_of: Callable[[str], LocationPreset | None],
                now_unix_s: float, max_age_s: float
                ) -> tuple[dict[str, list[ComfortMetrics]], str | None]:
    """
    Read and validate a record.

    Parameters
    ----------
    path : Path
        Record file.
    preset_of : callable
        Location -> its current preset, or None for a location no longer metered (its
        parts are left out).
    now_unix_s : float
        Wall-clock time now [s since the epoch].
    max_age_s : float
        A record written longer ago belongs to a previous shift [s].

    Returns
    -------
    (dict, str or None)
        Location -> partial exposures (empty when there is no file or it is too old), and a
        note for the log (None when nothing needs saying).

    Raises
    ------
    RecordError
        The file cannot be read, does not parse, or holds a wrong value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        return {}, None
    except (OSError, UnicodeDecodeError) as err:
        raise RecordError(f'exposure record {path}: cannot read it ({err})') from None
    try:
        doc = json.loads(text)
    except ValueError as err:
        raise RecordError(f'exposure record {path}: not JSON ({err})') from None
    if not isinstance(doc, dict) or doc.get('schema') != SCHEMA:
        raise RecordError(f'exposure record {path}: not a {SCHEMA} document')
    try:
        written = _num(doc.get('written_unix_s'), 'written_unix_s')
        if not isinstance(doc.get('locations'), dict):
            raise RecordError('locations is not a mapping')
        age = now_unix_s - written
        if age > max_age_s:
            return {}, (f'exposure record {path} is {age / 3600.0:.3g} h old (more than '
                        f'{max_age_s / 3600.0:.3g} h): a new shift, started afresh')
        out: dict[str, list[ComfortMetrics]] = {}
        skipped = []
        for loc, parts in doc['locations'].items():
            if not isinstance(parts, list):
                raise RecordError(f'locations.{loc} is not a list')
            p = preset_of(str(loc))
            if p is None:
                skipped.append(str(loc))
                continue
            out[str(loc)] = [parse_part(d, p, f'locations.{loc}[{i}]')
                             for i, d in enumerate(parts)]
    except RecordError as err:
        raise RecordError(f'exposure record {path}: {err}') from None
    n = sum(len(v) for v in out.values())
    note = f'exposure record {path}: {n} partial exposure(s) of {len(out)} location(s) ' \
        'continued'
    if skipped:
        note += f' ({", ".join(skipped)} no longer metered: left out)'
    return out, note
