# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The catalog of thesis structures (DESIGN.md "Model catalog names") and the model summary.

``build_model(name, mass_kg=..., height_m=..., posture=..., overrides=...)`` builds one
structure for one subject with the thesis_check defaults ("Nominal structures"); overrides are
parameter values or options by name. ``model_summary`` is the ``wbv-ros model --json`` layout.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
import scipy.optimize

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import anthropometry as anth, seated, supine
from wbv_ros.core.models.elements import ParamSet
from wbv_ros.core.models.model import BiodynamicModel, PEAK_BAND_HZ

__all__ = [
    'build_model', 'Builder', 'catalog_entry', 'CatalogEntry', 'find_peaks', 'list_models',
    'model_summary'
]

Builder = Callable[[str, str, dict[str, Any], ParamSet], BiodynamicModel]


@dataclass(frozen=True)
class CatalogEntry:
    """
    One catalog structure.

    Attributes
    ----------
    name : str
        Catalog name.
    description : str
        One line.
    subject : tuple
        Default (mass [kg], stature [m], posture).
    postures : tuple of str
        Accepted postures.
    builder : callable
        ``builder(name, family, subject, paramset) -> BiodynamicModel``.
    """

    name: str
    description: str
    subject: tuple[float, float, str]
    postures: tuple[str, ...]
    builder: Builder


def _entry(name: str, desc: str, subject: tuple[float, float], postures: tuple[str, ...],
           fn: Callable[..., BiodynamicModel], flag: bool) -> CatalogEntry:
    def build(nm: str, fam: str, subj: dict[str, Any], ps: ParamSet) -> BiodynamicModel:
        return fn(nm, fam, subj, ps, flag)

    return CatalogEntry(name, desc, (subject[0], subject[1], postures[0]), postures, build)


_PLANAR = ('neutral', 'flexion')
_POST3D = ('neutral', 'flexion', 'lateral_flexion', 'rotation')
_SUP = ('supine',)
_CATALOG: dict[str, CatalogEntry] = {e.name: e for e in (
    _entry('seated_headneck_1dof_passive', '1-DOF inverted pendulum (Sec. 2.4, Table 4)',
           anth.SEATED_PLANAR_SUBJECT, _PLANAR, seated.build_1dof, False),
    _entry('seated_headneck_1dof_muscle', '1-DOF + muscle law (Sec. 2.5)',
           anth.SEATED_PLANAR_SUBJECT, _PLANAR, seated.build_1dof, True),
    _entry('seated_headneck_2dof_passive', '2-DOF sagittal (Sec. 2.6, Table 7)',
           anth.SEATED_PLANAR_SUBJECT, _PLANAR, seated.build_2dof, False),
    _entry('seated_headneck_2dof_muscle', '2-DOF sagittal + muscle law (Sec. 2.6.3)',
           anth.SEATED_PLANAR_SUBJECT, _PLANAR, seated.build_2dof, True),
    _entry('seated_headneck_3d_passive', 'one-link 3-DOF 3D (Sec. 3.3.1, Table 9)',
           anth.SEATED_3D_SUBJECT, _POST3D, seated.build_3d, False),
    _entry('seated_headneck_3d_muscle', 'one-link 3D + muscle law (Sec. 3.3.2, Table 10)',
           anth.SEATED_3D_SUBJECT, _POST3D, seated.build_3d, True),
    _entry('supine_planar_rigid', 'planar supine 6-DOF, rigid support (Sec. 4.3.1, Table 13)',
           anth.SUPINE_SUBJECT, _SUP, supine.build_planar, False),
    _entry('supine_planar_litter', 'planar supine 6-DOF on litter (Sec. 4.3.2, Table 14)',
           anth.SUPINE_SUBJECT, _SUP, supine.build_planar, True),
    _entry('supine_3d_rigid', '3D supine 18-DOF, rigid support (Sec. 5.5.1, Table 17)',
           anth.SUPINE_SUBJECT, _SUP, supine.build_3d, False),
    _entry('supine_3d_litter', '3D supine 18-DOF on litter (Sec. 5.5.2, Table 18)',
           anth.SUPINE_SUBJECT, _SUP, supine.build_3d, True),
)}


def list_models() -> list[str]:
    """Catalog names, in DESIGN.md order."""
    return list(_CATALOG)


def catalog_entry(name: str) -> CatalogEntry:
    """
    Look up a catalog structure.

    Raises
    ------
    ModelError
        Unknown name (the message lists the catalog).
    """
    try:
        return _CATALOG[name]
    except KeyError:
        raise ModelError(f'unknown model family {name!r}; catalog: {list_models()}') from None


def build_model(name: str, mass_kg: float | None = None, height_m: float | None = None,
                posture: str | None = None, overrides: dict[str, Any] | None = None,
                model_name: str | None = None) -> BiodynamicModel:
    """
    Build a catalog structure for one subject.

    Parameters
    ----------
    name : str
        Catalog name (``list_models()``).
    mass_kg : float, optional
        Body mass [kg] (default: the thesis' identification-set mean for this model).
    height_m : float, optional
        Stature [m] (default as for mass).
    posture : str, optional
        Seated: 'neutral' | 'flexion' (planar), plus 'lateral_flexion' | 'rotation' (3D);
        supine: 'supine'. Default: the first listed.
    overrides : dict, optional
        Parameter values (e.g. ``{'k': 10.0}``) and options (e.g. ``{'inertia': 'centroidal',
        'delay_s': 0.01}``) by name.
    model_name : str, optional
        Name of the built model (default: the catalog name).

    Raises
    ------
    ModelError
        Unknown name, posture, parameter or option; non-physical values (the message names
        the field).
    """
    entry = catalog_entry(name)
    mass = entry.subject[0] if mass_kg is None else mass_kg
    height = entry.subject[1] if height_m is None else height_m
    post = entry.subject[2] if posture is None else posture
    for field, val, lo, hi in (('mass_kg', mass, 1.0, 500.0), ('height_m', height, 0.3, 3.0)):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise ModelError(f'subject {field} must be a number, got {val!r}')
        if not lo <= float(val) <= hi:
            raise ModelError(f'subject {field} = {val} outside the physical range [{lo}, {hi}]')
    if post not in entry.postures:
        raise ModelError(f'posture {post!r} is not available for {name} '
                         f'(use one of {list(entry.postures)})')
    subject = {'mass_kg': float(mass), 'height_m': float(height), 'posture': post}
    return entry.builder(model_name or name, name, subject, ParamSet(overrides))


def find_peaks(f_hz: ArrayLike, mag_fn: Callable[[float], float]) -> list[tuple[float, float]]:
    """
    Local maxima of a magnitude curve strictly inside 0.5-20 Hz, largest first.

    Parameters
    ----------
    f_hz : array_like
        Grid (ascending) [Hz] on which ``mag_fn`` is first sampled.
    mag_fn : callable
        |H| at one frequency [Hz].

    Returns
    -------
    list of (frequency_hz, magnitude)
        Each grid maximum refined by a bounded scalar maximisation between its neighbours.
    """
    f = np.asarray(f_hz, dtype=np.float64)
    return _peaks_from_samples(f, np.array([mag_fn(x) for x in f]), mag_fn)


def model_summary(model: BiodynamicModel, n_grid: int = 1200) -> dict[str, Any]:
    """
    Summarize a model in the ``wbv-ros model --json`` layout (DESIGN.md).

    Returns
    -------
    dict
        ``{"model", "stable", "natural_frequencies_hz", "channels": [{"output", "input",
        "peaks": [{"frequency_hz", "magnitude"}]}]}``; peaks are local maxima of |H| between
        0.5 and 20 Hz (log grid of ``n_grid`` points, refined), largest first.
    """
    grid = np.geomspace(PEAK_BAND_HZ[0], PEAK_BAND_HZ[1], n_grid)
    h = np.abs(model.frequency_response(grid))
    channels = []
    for o, out_lab in enumerate(model.output_labels):
        for j, in_lab in enumerate(model.input_labels):
            if np.max(h[o, j]) < 1e-12:
                continue

            def mag(x: float, o: int = o, j: int = j) -> float:
                return float(np.abs(model.frequency_response([x])[o, j, 0]))

            peaks = _peaks_from_samples(grid, h[o, j], mag)
            channels.append({'output': out_lab, 'input': in_lab,
                             'peaks': [{'frequency_hz': f, 'magnitude': m} for f, m in peaks]})
    return {
        'model': model.name,
        'stable': bool(model.state_space().is_stable()),
        'natural_frequencies_hz': [float(x) for x in model.natural_frequencies_hz()],
        'channels': channels,
    }


def _peaks_from_samples(grid: np.ndarray, mag: np.ndarray, mag_fn: Callable[[float], float]
                        ) -> list[tuple[float, float]]:
    out = []
    for i in range(1, grid.size - 1):
        if mag[i] > mag[i - 1] and mag[i] >= mag[i + 1]:
            res = scipy.optimize.minimize_scalar(lambda x: -mag_fn(x),
                                                 bounds=(grid[i - 1], grid[i + 1]),
                                                 method='bounded',
                                                 options={'xatol': 1e-7 * grid[i]})
            if PEAK_BAND_HZ[0] < res.x < PEAK_BAND_HZ[1]:
                out.append((float(res.x), float(-res.fun)))
    out.sort(key=lambda t: -t[1])
    return out
