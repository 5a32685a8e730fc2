# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Platform-to-body metrics: SEAT values and the weighted transmissibility.

SEAT (seat effective amplitude transmissibility, ISO 10326-1 convention)
-----------------------------------------------------------------------
Per axis, the ratio of a body location's frequency-weighted value to the platform's:
``SEAT_rms = a_w,body / a_w,platform`` and, for shocks, ``SEAT_vdv = VDV_body / VDV_platform``
(a ratio, not a percentage: 1.0 = 100 %). Both meters should use the same weightings (the
node and ``wbv-ros analyze`` give every location the same posture preset); the result says
whether they did. A platform value of zero gives ``nan``.

Weighted transmissibility
-------------------------
From the spectral core (H1 of the platform -> body pair and the platform's auto-spectrum
``Gxx``), with ``W`` the analog ISO 2631-1 weighting of the input axis::

    T_w = sqrt( integral |H(f)|**2 W(f)**2 Gxx(f) df / integral W(f)**2 Gxx(f) df )

over 0.5-80 Hz (capped at the Nyquist frequency of the spectra). It is the ratio of the
weighted r.m.s. of the output part that is coherent with the input to the weighted r.m.s. of
the input, i.e. the SEAT value a linear transfer function predicts; bins where H is not
finite are left out of both integrals. :class:`InputSpectrum` accumulates ``Gxx`` from the same
aligned blocks the :class:`~wbv_ros.core.pipeline.TransmissibilityPipeline` averages.

The meters whose values SEAT divides are in :mod:`wbv_ros.core.comfort`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.align import AlignedBlock, Event
from wbv_ros.core.comfort.iso import Triple
from wbv_ros.core.comfort.meter import ComfortMetrics
from wbv_ros.core.errors import DataError
from wbv_ros.core.pipeline import AXES, TransmissibilityPipeline
from wbv_ros.core.spectral import CrossSpectralAccumulator, Transmissibility
from wbv_ros.core.weighting import analog_response

__all__ = ['FloatArray', 'InputSpectrum', 'seat_values', 'SeatValues', 'WEIGHTED_BAND_HZ',
           'weighted_transmissibilities', 'weighted_transmissibility']

FloatArray = NDArray[np.float64]

WEIGHTED_BAND_HZ = (0.5, 80.0)
"""Integration band of the weighted transmissibility (ISO 2631-1 comfort range) [Hz]."""


def _ratio3(num: Sequence[float], den: Sequence[float]) -> Triple:
    out = []
    for n, d in zip(num, den):
        out.append(float(n) / float(d) if d > 0.0 and math.isfinite(d) else math.nan)
    return (out[0], out[1], out[2])


@dataclass(frozen=True)
class SeatValues:
    """
    SEAT ratios of one body location against the platform, per axis x, y, z.

    Attributes
    ----------
    aw : tuple of 3 float
        ``a_w,body / a_w,platform`` [-].
    vdv : tuple of 3 float
        ``VDV_body / VDV_platform`` [-].
    weightings_match : bool
        Both locations used the same weighting on every axis.
    """

    aw: Triple
    vdv: Triple
    weightings_match: bool


def seat_values(body: ComfortMetrics, platform: ComfortMetrics) -> SeatValues:
    """
    SEAT values of a body location from two meters' metrics.

    Parameters
    ----------
    body, platform : ComfortMetrics
        Metrics of the body location and of the platform (same time span).

    Returns
    -------
    SeatValues
    """
    return SeatValues(aw=_ratio3(body.a_w, platform.a_w), vdv=_ratio3(body.vdv, platform.vdv),
                      weightings_match=body.preset.weightings == platform.preset.weightings)


def weighted_transmissibility(f: ArrayLike, h: ArrayLike, gxx: ArrayLike, weighting: str,
                              band_hz: Sequence[float] = WEIGHTED_BAND_HZ) -> float:
    """
    Weighted transmissibility of one channel (module docstring).

    Parameters
    ----------
    f : array_like, shape (nf,)
        Frequencies, uniformly spaced [Hz].
    h : array_like, shape (nf,)
        Transfer function body / platform (H1) [-].
    gxx : array_like, shape (nf,)
        Input auto-spectral density [(m/s²)²/Hz].
    weighting : str
        ISO 2631-1 weighting of the input axis ('Wk', 'Wd', ...).
    band_hz : (float, float)
        Integration band [Hz].

    Returns
    -------
    float
        ``T_w`` [-]; nan when the band holds no usable bin or no input power.
    """
    f = np.asarray(f, dtype=np.float64)
    mag2 = np.abs(np.asarray(h, dtype=np.complex128)) ** 2
    g = np.real(np.asarray(gxx, dtype=np.complex128))
    if not (f.shape == mag2.shape == g.shape):
        raise DataError(f'f, h and gxx must have one shape, got {f.shape}, {mag2.shape}, '
                        f'{g.shape}')
    sel = (f >= band_hz[0]) & (f <= band_hz[1]) & (f > 0.0) & np.isfinite(mag2) \
        & np.isfinite(g)
    if not np.any(sel):
        return math.nan
    w2g = _weighting_power(weighting, f)[sel] * np.maximum(g[sel], 0.0)
    den = float(np.sum(w2g))
    if not den > 0.0:
        return math.nan
    return math.sqrt(float(np.sum(mag2[sel] * w2g)) / den)


_POWER_CACHE: dict[tuple[str, bytes], FloatArray] = {}


def _weighting_power(weighting: str, f: FloatArray) -> FloatArray:
    """
    ``|W(f)|**2`` of an analog weighting on a frequency grid, kept per (weighting, grid).

    A live estimate has one fixed grid: its weighting is evaluated once, not per update (the
    values are those of ``analog_response`` elementwise, so indexing the whole grid later
    gives the same numbers as evaluating the selected bins).
    """
    key = (weighting, f.tobytes())
    w2 = _POWER_CACHE.get(key)
    if w2 is None:
        if len(_POWER_CACHE) >= 32:  # bounded: an offline run over many grids
            _POWER_CACHE.clear()
        w2 = _POWER_CACHE[key] = np.abs(analog_response(weighting, f)) ** 2
        w2.setflags(write=False)
    return w2


def weighted_transmissibilities(tr: Transmissibility, gxx: ArrayLike,
                                weightings: Mapping[str, str],
                                band_hz: Sequence[float] = WEIGHTED_BAND_HZ
                                ) -> dict[str, float]:
    """
    Weighted transmissibility of every same-axis channel of an estimate.

    Parameters
    ----------
    tr : Transmissibility
        H1 estimate; labels like ``head.z`` / ``platform.z``.
    gxx : array_like, shape (nf, p)
        Auto-spectra of the inputs, in the order of ``tr.input_labels``
        [(m/s²)²/Hz].
    weightings : mapping
        Axis ('x', 'y', 'z') -> weighting of that platform axis.
    band_hz : (float, float)
        Integration band [Hz].

    Returns
    -------
    dict
        ``'head.z'`` -> ``T_w`` of ``head.z / platform.z`` [-].
    """
    g = np.asarray(gxx)
    out = {}
    for j, o in enumerate(tr.output_labels):
        for i, inp in enumerate(tr.input_labels):
            axis = inp.split('.')[-1]
            if o.split('.')[-1] != axis or axis not in weightings:
                continue
            out[o] = weighted_transmissibility(tr.f, tr.h1[:, j, i], g[:, i],
                                               weightings[axis], band_hz)
    return out


class InputSpectrum:
    """
    Platform auto-spectra accumulated beside a transmissibility pipeline.

    Registers a block and an event listener on ``pipeline`` and averages the input axes'
    auto-spectra with the pipeline's Welch settings; a restart (break) of the pipeline restarts
    (cuts) this estimate at the same grid sample, so its segments are the pipeline's for any
    block split. :meth:`sync` follows a ``pipeline.reset()``.

    Parameters
    ----------
    pipeline : TransmissibilityPipeline
        The pipeline whose aligned blocks are used.
    """

    def __init__(self, pipeline: TransmissibilityPipeline) -> None:
        self.pipeline = pipeline
        cfg = pipeline.config
        self._cols = np.array([AXES.index(a) for a in cfg.input_axes])
        self._acc = CrossSpectralAccumulator(cfg.welch(), len(self._cols), 0)
        self._restarts = pipeline.restarts
        self._discarded = pipeline.discarded_samples
        pipeline.block_listeners.append(self._on_block)
        pipeline.event_listeners.append(self._on_event)

    def _on_block(self, block: AlignedBlock) -> None:
        self._acc.push(block.values[:, self._cols])

    def _on_event(self, event: Event) -> None:
        # Exactly where the pipeline reacts: a reaction in sync() (after the whole push) would
        # also drop the samples that followed the event in the same push.
        if event.kind == 'restart':
            self._acc.reset()
        else:
            self._acc.discard_partial()
        self._restarts = self.pipeline.restarts
        self._discarded = self.pipeline.discarded_samples

    def sync(self) -> None:
        """Follow a reset of the pipeline (restarts and breaks are followed as they come)."""
        if self.pipeline.restarts != self._restarts:
            self._restarts = self.pipeline.restarts
            self._acc.reset()
        if self.pipeline.discarded_samples != self._discarded:
            self._discarded = self.pipeline.discarded_samples
            self._acc.discard_partial()

    def reset(self) -> None:
        """Forget the averages."""
        self._acc.reset()

    @property
    def ready(self) -> bool:
        """True once a segment has been averaged."""
        return self._acc.n_averages > 0

    @property
    def version(self) -> int:
        """Changes whenever :meth:`gxx` would (a segment averaged, a reset)."""
        return self._acc.version

    def gxx(self) -> FloatArray:
        """
        Return the current input auto-spectra.

        Returns
        -------
        ndarray, shape (nf, p)
            [(m/s²)²/Hz], inputs in the pipeline's ``input_axes`` order.
        """
        cs = self._acc.estimate()
        return np.real(np.einsum('kii->ki', cs.gxx))
