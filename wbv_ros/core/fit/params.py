# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Free parameters of an identification: which, their bounds, and the optimizer's transforms.

Parameters are fitted in log space (positive by construction) within physiological bounds
(``UNIT_BOUNDS`` by unit); full symmetric joint matrices (the 3D head-neck K and C) through
Cholesky factors, so the damping stays PSD and the static stiffness PD; scalar joint springs
that carry gravity get a lower bound that keeps the posture statically stable.
:class:`ParamMap` maps the optimizer vector u to the physical values phi and back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.models import build_model, load_model_file
from wbv_ros.core.models.model import BiodynamicModel

if TYPE_CHECKING:
    from wbv_ros.core.fit.evaluate import ModelEval

FloatArray = NDArray[np.float64]

__all__ = ['default_free', 'default_free_all', 'derived_quantities', 'make_params',
           'parameter_bounds', 'ParamBlock', 'ParamMap', 'resolve_model', 'template_overrides',
           'UNIT_BOUNDS']


#: Physiological bounds by unit (lo, hi). They cover the thesis' optimisation bounds
#: (Eqs. 4.25 ff., 5.27/5.28: 1e-3..1e6) and every published value, and keep signs physical.
UNIT_BOUNDS: dict[str, tuple[float, float]] = {
    'N/m': (1.0, 1e7),
    'N s/m': (1e-3, 1e6),
    'N m/rad': (1e-3, 1e7),
    'N m s/rad': (1e-5, 1e6),
    '1': (1e-6, 1.0),
    's^2': (1e-6, 1.0),
}


_NOT_FREE_UNITS = ('m', 'deg', 'kg', 'kg m^2')


_CHOL_GROUPS = {
    'stiffness': ('k11', 'k12', 'k13', 'k22', 'k23', 'k33'),
    'damping': ('c11', 'c12', 'c13', 'c22', 'c23', 'c33'),
}


_TRI = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def default_free(model: BiodynamicModel) -> tuple[str, ...]:
    """
    Return the parameters a catalog structure identifies by default.

    Stiffness, damping and muscle parameters of the structure (not anthropometry, posture or
    sensor offsets). Litter structures follow the thesis' two-stage procedure (Sec. 4.3.2,
    5.5.2): the human parameters are those of the rigid-support fit and only the litter is
    free (``kb``/``cb`` of Table 14, or the ``mu`` ratios).
    """
    names = [k for k, p in model.params.items()
             if not p.derived and p.unit not in _NOT_FREE_UNITS]
    if model.family.endswith('_litter'):
        litter = [k for k in names if k.startswith(('kb', 'cb', 'mu_'))]
        return tuple(litter)
    return tuple(names)


def parameter_bounds(model: BiodynamicModel, name: str) -> tuple[float, float]:
    """
    Physiological bounds of one parameter (``UNIT_BOUNDS`` by unit).

    Raises
    ------
    ConfigError
        Unknown parameter, or one that cannot be fitted (length, angle, mass).
    """
    if name not in model.params:
        raise ConfigError(f'unknown parameter {name!r} of {model.family} '
                          f'(fittable: {list(default_free_all(model))})')
    par = model.params[name]
    if par.unit not in UNIT_BOUNDS:
        raise ConfigError(f'parameter {name!r} ({par.unit}) cannot be fitted: only stiffness, '
                          'damping, muscle and litter parameters are identified')
    return UNIT_BOUNDS[par.unit]


def default_free_all(model: BiodynamicModel) -> tuple[str, ...]:
    """Every parameter of the model that could be freed (by unit)."""
    return tuple(k for k, p in model.params.items() if p.unit in UNIT_BOUNDS)


def template_overrides(model: BiodynamicModel) -> dict[str, Any]:
    """Options and non-derived parameter values that rebuild ``model`` with build_model."""
    out: dict[str, Any] = dict(model.options)
    out.update({k: p.value for k, p in model.params.items() if not p.derived})
    return out


def derived_quantities(model: BiodynamicModel, values: Mapping[str, float]
                       ) -> dict[str, float]:
    """
    Quantities derived from fitted parameters: the litter ratios of Table 14/15.

    ``mu_k_i = kb_i / (k_i + kb_i)``, ``mu_c_i = cb_i / (c_i + cb_i)`` for the planar litter
    with Table-14 springs.
    """
    vals = {k: p.value for k, p in model.params.items()}
    vals.update(values)
    out = {}
    for i in (1, 2, 3):
        if f'kb{i}' in vals and f'k{i}' in vals:
            out[f'mu_k{i}'] = vals[f'kb{i}'] / (vals[f'k{i}'] + vals[f'kb{i}'])
        if f'cb{i}' in vals and f'c{i}' in vals:
            out[f'mu_c{i}'] = vals[f'cb{i}'] / (vals[f'c{i}'] + vals[f'cb{i}'])
    return out


@dataclass
class ParamBlock:
    """One block of the optimizer vector: a log or linear scalar, or a 3x3 Cholesky factor."""

    kind: str                      # 'log' | 'linear' | 'chol'
    names: tuple[str, ...]
    lo: FloatArray
    hi: FloatArray
    offset: FloatArray | None = None   # chol: matrix added to L L^T


class ParamMap:
    """Optimizer vector u <-> free physical parameters phi (log / linear / Cholesky blocks)."""

    def __init__(self, free: Sequence[str], blocks: list[ParamBlock]) -> None:
        self.free = tuple(free)
        self.blocks = blocks
        self.index = {n: i for i, n in enumerate(self.free)}
        self.nu = sum(self._size(b) for b in blocks)

    @staticmethod
    def _size(b: ParamBlock) -> int:
        return 6 if b.kind == 'chol' else 1

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Return the lower and upper bounds of u (nu,) each."""
        lo = np.concatenate([b.lo for b in self.blocks])
        hi = np.concatenate([b.hi for b in self.blocks])
        return lo, hi

    def to_phi(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return phi (n,) and dphi/du (n, nu)."""
        phi = np.zeros(len(self.free))
        dphi = np.zeros((len(self.free), self.nu))
        j = 0
        for b in self.blocks:
            if b.kind == 'log':
                i = self.index[b.names[0]]
                phi[i] = math.exp(u[j])
                dphi[i, j] = phi[i]
                j += 1
            elif b.kind == 'linear':
                i = self.index[b.names[0]]
                phi[i] = u[j]
                dphi[i, j] = 1.0
                j += 1
            else:
                lmat, dl = _chol_from_u(u[j:j + 6])
                mat = lmat @ lmat.T + (b.offset if b.offset is not None else 0.0)
                for name, (r, c) in zip(b.names, _TRI):
                    i = self.index[name]
                    phi[i] = mat[r, c]
                    for v in range(6):
                        dm = dl[v] @ lmat.T + lmat @ dl[v].T
                        dphi[i, j + v] = dm[r, c]
                j += 6
        return phi, dphi

    def to_u(self, phi: FloatArray) -> FloatArray:
        """Return u (nu,) for phi (n,) (a Cholesky block's matrix floored to positive definite)."""
        u = []
        for b in self.blocks:
            if b.kind == 'log':
                u.append(math.log(phi[self.index[b.names[0]]]))
            elif b.kind == 'linear':
                u.append(phi[self.index[b.names[0]]])
            else:
                mat = np.zeros((3, 3))
                for name, (r, c) in zip(b.names, _TRI):
                    mat[r, c] = mat[c, r] = phi[self.index[name]]
                if b.offset is not None:
                    mat = mat - b.offset
                lam, vec = np.linalg.eigh(0.5 * (mat + mat.T))
                floor = 1e-3 * max(lam.max(), 1e-6)
                mat = (vec * np.maximum(lam, floor)) @ vec.T
                lmat = np.linalg.cholesky(mat)
                u.extend([math.log(lmat[0, 0]), lmat[1, 0], lmat[2, 0], math.log(lmat[1, 1]),
                          lmat[2, 1], math.log(lmat[2, 2])])
        return np.asarray(u, float)


def _chol_from_u(v: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
    # v = [log l00, l10, l20, log l11, l21, log l22]
    lmat = np.zeros((3, 3))
    pos = ((0, 0, True), (1, 0, False), (2, 0, False), (1, 1, True), (2, 1, False),
           (2, 2, True))
    dl = []
    for val, (r, c, is_log) in zip(v, pos):
        lmat[r, c] = math.exp(val) if is_log else val
    for val, (r, c, is_log) in zip(v, pos):
        d = np.zeros((3, 3))
        d[r, c] = lmat[r, c] if is_log else 1.0
        dl.append(d)
    return lmat, dl


def make_params(ev: ModelEval, free: tuple[str, ...], bnd: Mapping[str, tuple[float, float]],
                phi0: FloatArray, parametrization: str, notes: list[str]) -> ParamMap:
    """
    Build the map of the free parameters to the optimizer vector u.

    ``parametrization`` 'log' puts complete 3x3 joint stiffness and damping groups into
    Cholesky blocks and the other parameters on a log scale ('linear': all linear); lower bounds
    are raised to static stability. ``notes`` receives what was chosen.
    """
    blocks: list[ParamBlock] = []
    used: set[str] = set()
    if parametrization == 'log':
        for kind, names in _CHOL_GROUPS.items():
            if not set(names) <= set(free):
                continue
            offset = None
            if kind == 'stiffness':
                kmat = np.zeros((3, 3))
                for n, (r, c) in zip(names, _TRI):
                    kmat[r, c] = kmat[c, r] = ev.m0.params[n].value
                k_rest = ev.m0.stiffness - kmat if ev.m0.ndof == 3 else np.zeros((3, 3))
                lam, vec = np.linalg.eigh(-0.5 * (k_rest + k_rest.T))
                offset = (vec * np.maximum(lam, 0.0)) @ vec.T
                notes.append('joint stiffness K = G + L L^T (G: gravity stiffness it must '
                             'carry, L Cholesky factor): posture statically stable')
            else:
                notes.append('joint damping C = L L^T (Cholesky factor): C stays PSD')
            lo_u = np.array([math.log(1e-4), -1e3, -1e3, math.log(1e-4), -1e3, math.log(1e-4)])
            hi_u = np.array([math.log(1e3), 1e3, 1e3, math.log(1e3), 1e3, math.log(1e3)])
            blocks.append(ParamBlock('chol', names, lo_u, hi_u, offset))
            used.update(names)
    lo_stab = _stability_floor(ev, free, bnd)
    for i, name in enumerate(free):
        if name in used:
            continue
        lo, hi = bnd[name]
        if lo_stab.get(name, 0.0) > lo:
            notes.append(f'{name}: lower bound raised from {lo:g} to {lo_stab[name]:.4g} '
                         f'{ev.m0.params[name].unit} (static stability under gravity)')
            lo = lo_stab[name]
        if not lo < hi:
            raise ConfigError(f'bounds of {name}: lo={lo} must be < hi={hi}')
        if parametrization == 'log':
            if lo <= 0:
                raise ConfigError(f'bounds of {name}: lo={lo} must be > 0 for a log fit')
            blocks.append(ParamBlock('log', (name,), np.array([math.log(lo)]),
                                     np.array([math.log(hi)])))
        else:
            blocks.append(ParamBlock('linear', (name,), np.array([lo]), np.array([hi])))
        if not lo <= phi0[i] <= hi:
            notes.append(f'{name}: start {phi0[i]:g} outside [{lo:g}, {hi:g}], clipped')
    order = {n: i for i, n in enumerate(free)}
    blocks.sort(key=lambda b: order[b.names[0]])
    return ParamMap(free, blocks)


def _stability_floor(ev: ModelEval, free: Sequence[str],
                     bnd: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    """Uniform lower bound on PSD springs that keeps K PSD under gravity (0 = not needed)."""
    springs = [i for i, n in enumerate(free) if ev.affine[i] and np.any(ev.dk[i])
               and np.linalg.eigvalsh(ev.dk[i]).min() >= -1e-12 * np.abs(ev.dk[i]).max()
               and n not in _CHOL_GROUPS['stiffness']]
    if not springs:
        return {}
    k_rest = ev.m0.stiffness - np.tensordot(ev.phi0[springs], ev.dk[springs], 1)
    if np.linalg.eigvalsh(k_rest).min() >= -1e-9 * max(np.abs(ev.m0.stiffness).max(), 1.0):
        return {}
    total = ev.dk[springs].sum(axis=0)
    lo, hi = 0.0, 1.0
    while np.linalg.eigvalsh(k_rest + hi * total).min() < 0.0:
        hi *= 2.0
        if hi > 1e12:
            return {}
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.eigvalsh(k_rest + mid * total).min() < 0.0:
            lo = mid
        else:
            hi = mid
    return {free[i]: 1.05 * hi for i in springs}


def resolve_model(spec: str, mass_kg: float | None = None, height_m: float | None = None,
                  posture: str | None = None) -> BiodynamicModel:
    """
    Return the template model of a fit or a diagnosis: a catalog name or a model file.

    Parameters
    ----------
    spec : str
        Catalog structure name, or the path of a model file (``.yaml``/``.yml`` or an
        existing file).
    mass_kg, height_m : float, optional
        Subject body mass [kg] and stature [m]; None keeps the catalog default (name) or the
        file's subject.
    posture : str, optional
        Seated posture; None keeps the default or the file's.

    Returns
    -------
    BiodynamicModel
        For a file with a new subject, the file's structure rebuilt for that subject with
        the file's parameter values and options.

    Raises
    ------
    ModelError
        Unknown catalog name, unreadable or invalid file.
    """
    if spec.endswith(('.yaml', '.yml')) or Path(spec).is_file():
        model = load_model_file(spec)
        if mass_kg is None and height_m is None and posture is None:
            return model
        subj = model.subject
        return build_model(model.family, mass_kg or subj['mass_kg'],
                           height_m or subj['height_m'], posture or subj['posture'],
                           template_overrides(model), model_name=model.name)
    return build_model(spec, mass_kg, height_m, posture)
