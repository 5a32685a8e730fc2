# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The subject of each recording: body mass and stature from a sidecar file or an option.

A multi-subject identification fits one set of stiffness and damping parameters to several
people; each recording's model must carry its own subject's anthropometry (segment masses,
lengths, inertias: :mod:`wbv_ros.core.models.anthropometry`), or the parameters absorb the
differences in geometry. The subject of a recording comes from, first to last:

* ``--subject BAG=MASS,HEIGHT`` (kg, m; ``BAG`` as given on the command line);
* a sidecar file ``<bag>/subject.yaml`` (a rosbag2 directory) or ``<bag>.subject.yaml``
  (a ROS 1 bag or plain file) with ``mass_kg``, ``height_m`` and optionally ``posture``,
  read through :func:`wbv_ros.core.files.read_yaml` (size and depth bounded);
* the model's subject (``--mass`` / ``--height`` or the catalog's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
import math
from pathlib import Path
from typing import Any

from wbv_ros.core.errors import ConfigError

__all__ = ['HEIGHT_RANGE_M', 'MASS_RANGE_KG', 'SIDECAR', 'parse_subject_options', 'read_sidecar',
           'recording_subject', 'sidecar_path', 'with_subjects']

SIDECAR = 'subject.yaml'
_KEYS = ('mass_kg', 'height_m', 'posture')
#: Plausible adult ranges (the catalog accepts 1-500 kg and 0.3-3 m; a sidecar outside these
#: is a typo, e.g. height in cm).
MASS_RANGE_KG = (20.0, 300.0)
HEIGHT_RANGE_M = (1.0, 2.5)


def _checked(mass: float, height: float, where: str) -> tuple[float, float]:
    if not (math.isfinite(mass) and MASS_RANGE_KG[0] <= mass <= MASS_RANGE_KG[1]):
        raise ConfigError(f'{where}: mass {mass:g} kg outside {MASS_RANGE_KG[0]:g}-'
                          f'{MASS_RANGE_KG[1]:g} kg')
    if not (math.isfinite(height) and HEIGHT_RANGE_M[0] <= height <= HEIGHT_RANGE_M[1]):
        raise ConfigError(f'{where}: height {height:g} m outside {HEIGHT_RANGE_M[0]:g}-'
                          f'{HEIGHT_RANGE_M[1]:g} m (stature in metres)')
    return mass, height


def parse_subject_options(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """
    ``--subject BAG=MASS,HEIGHT`` items → bag → ``{'mass_kg', 'height_m'}``.

    Raises
    ------
    ConfigError
        Malformed item, not a number, implausible value, a bag given twice (one line).
    """
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        bag, sep, rest = item.rpartition('=')
        parts = rest.split(',')
        if not sep or not bag or len(parts) != 2:
            raise ConfigError(f'--subject {item!r} must be BAG=MASS,HEIGHT (kg, m)')
        try:
            mass, height = float(parts[0]), float(parts[1])
        except ValueError:
            raise ConfigError(f'--subject {item!r}: MASS,HEIGHT must be numbers') from None
        _checked(mass, height, f'--subject {item}')
        key = str(Path(bag))
        if key in out:
            raise ConfigError(f'--subject: {bag} given twice')
        out[key] = {'mass_kg': mass, 'height_m': height}
    return out


def sidecar_path(bag: str | Path) -> Path | None:
    """Return the subject sidecar of a recording, or None when it has none."""
    bag = Path(bag)
    for cand in (bag / SIDECAR, bag.with_name(bag.name + '.' + SIDECAR)):
        if cand.is_file():
            return cand
    return None


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """
    One subject file: ``mass_kg`` [kg], ``height_m`` [m], optional ``posture``.

    Raises
    ------
    ConfigError
        Unreadable, not a mapping, unknown or missing keys, implausible values (one line
        starting with the path).
    """
    from wbv_ros.core.files import read_yaml
    doc = read_yaml(path, max_bytes=64 * 1024, max_depth=4)
    if not isinstance(doc, Mapping):
        raise ConfigError(f'{path}: must be a mapping with mass_kg and height_m')
    unknown = sorted(str(k) for k in doc if k not in _KEYS)
    if unknown:
        raise ConfigError(f'{path}: unknown key {unknown[0]!r} (expected {", ".join(_KEYS)})')
    try:
        mass, height = float(doc['mass_kg']), float(doc['height_m'])
    except KeyError as err:
        raise ConfigError(f'{path}: missing {err.args[0]}') from None
    except (TypeError, ValueError):
        raise ConfigError(f'{path}: mass_kg and height_m must be numbers') from None
    _checked(mass, height, str(path))
    out: dict[str, Any] = {'mass_kg': mass, 'height_m': height}
    if doc.get('posture') is not None:
        out['posture'] = str(doc['posture'])
    return out


def recording_subject(bag: str | Path, options: Mapping[str, Mapping[str, Any]] | None = None
                      ) -> dict[str, Any] | None:
    """Return the subject of one recording (option, then sidecar), None: the model's."""
    key = str(Path(bag))
    if options and key in options:
        return dict(options[key])
    side = sidecar_path(bag)
    return read_sidecar(side) if side is not None else None


def with_subjects(records: Sequence[Any], bags: Sequence[str | Path],
                  items: Sequence[str] = ()) -> list[Any]:
    """
    Give each record (``FrfData``, one per bag, same order) its subject.

    Parameters
    ----------
    records : sequence of FrfData
        Spectra of the recordings.
    bags : sequence of path
        The recordings, as given on the command line.
    items : sequence of str
        ``--subject BAG=MASS,HEIGHT`` items.

    Raises
    ------
    ConfigError
        A bad item or sidecar, or a ``--subject`` that names no recording.
    """
    opts = parse_subject_options(items)
    names = {str(Path(b)) for b in bags}
    stray = [b for b in opts if b not in names]
    if stray:
        raise ConfigError(f'--subject {stray[0]}: not one of the recordings '
                          f'({", ".join(sorted(names))})')
    out = []
    for rec, bag in zip(records, bags):
        subj = recording_subject(bag, opts)
        out.append(rec if subj is None else dataclasses.replace(rec, subject=subj))
    return out
