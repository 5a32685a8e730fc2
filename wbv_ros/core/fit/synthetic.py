# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Synthetic recordings of a catalog model for identification tests and benchmarks.

The platform moves with exactly band-limited random acceleration (white noise shaped in the
frequency domain), the model's realized state space is simulated at ``oversample`` times the
output rate with a first-order hold (exact for the piecewise-linear input, no half-sample
delay: the estimate differs from H(jw) only by sinc^2(f / fs_sim), 3e-4 at 20 Hz for the
default 2 kHz), outputs are taken every ``oversample``-th sample and sensor noise is added to
platform and body channels. ``synthetic_frf`` turns a recording into H1 with the streaming
core (:class:`~wbv_ros.core.spectral.CrossSpectralAccumulator`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
import scipy.signal

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models import simulate, StateSpace
from wbv_ros.core.models.model import BiodynamicModel
from wbv_ros.core.spectral import CrossSpectralAccumulator, transmissibility, WelchConfig

__all__ = ['band_limited_noise', 'synthetic_frf', 'synthetic_recording']

FloatArray = NDArray[np.float64]


def band_limited_noise(n: int, fs: float, band_hz: Sequence[float], rms: float,
                       rng: np.random.Generator) -> FloatArray:
    """
    Gaussian noise with a flat spectrum exactly inside ``band_hz`` and nothing outside.

    Parameters
    ----------
    n : int
        Samples.
    fs : float
        Sample rate [Hz].
    band_hz : (lo, hi)
        Pass band [Hz].
    rms : float
        RMS of the result [m/s^2].
    rng : numpy.random.Generator
        Random source.
    """
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    spec[(f < band_hz[0]) | (f > band_hz[1])] = 0.0
    x = np.fft.irfft(spec, n)
    return x * (rms / max(float(np.std(x)), 1e-300))


def synthetic_recording(model: BiodynamicModel, duration_s: float, fs: float = 100.0, *,
                        inputs: Sequence[str] | None = None, oversample: int = 20,
                        band_hz: Sequence[float] = (0.1, 25.0), input_rms: float = 1.0,
                        input_noise: float = 0.003, output_noise: float = 0.03,
                        seed: int = 0, settle_s: float = 5.0
                        ) -> tuple[FloatArray, FloatArray, tuple[str, ...], tuple[str, ...]]:
    """
    Simulate platform and body accelerations of a model on a random-vibration rig.

    Parameters
    ----------
    model : BiodynamicModel
        Truth.
    duration_s : float
        Length of the recording [s].
    fs : float
        Output sample rate [Hz].
    inputs : sequence of str, optional
        Platform axes excited (default all of the model's inputs), each with its own noise.
    oversample : int
        Simulation rate / output rate.
    band_hz : (lo, hi)
        Excitation band [Hz].
    input_rms : float
        RMS of each excited platform axis [m/s^2].
    input_noise, output_noise : float
        White sensor noise RMS on platform and body channels [m/s^2].
    seed : int
        Random seed.
    settle_s : float
        Simulated and dropped before the recording starts [s].

    Returns
    -------
    u : numpy.ndarray (n, p)
        Measured platform acceleration of the excited axes.
    y : numpy.ndarray (n, q)
        Measured body accelerations (the model's outputs).
    input_labels, output_labels : tuple of str
    """
    if duration_s <= 0 or fs <= 0 or oversample < 1:
        raise ConfigError('duration_s, fs and oversample must be positive')
    ins = tuple(model.input_labels if inputs is None else inputs)
    ss = model.state_space().select(inputs=ins)
    rng = np.random.default_rng(seed)
    fs_sim = fs * oversample
    n_out = int(round(duration_s * fs))
    n_settle = int(round(settle_s * fs))
    n_sim = (n_out + n_settle) * oversample
    u_sim = np.column_stack([band_limited_noise(n_sim, fs_sim, band_hz, input_rms, rng)
                             for _ in ins])
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((ss.a, ss.b, ss.c, ss.d), 1.0 / fs_sim,
                                                   method='foh')
    sys_d = StateSpace(ad, bd, cd, dd, 1.0 / fs_sim)
    y_sim = simulate(sys_d, u_sim)
    u = u_sim[::oversample][n_settle:]
    y = y_sim[::oversample][n_settle:]
    u = u + input_noise * rng.standard_normal(u.shape)
    y = y + output_noise * rng.standard_normal(y.shape)
    return u, y, ins, tuple(model.output_labels)


def synthetic_frf(model: BiodynamicModel, duration_s: float, fs: float = 100.0,
                  nperseg: int = 512, *, source: str = 'synthetic', **kw: object) -> FrfData:
    """
    H1 and coherence of a :func:`synthetic_recording` (Hann, 50 % overlap).

    Keyword arguments go to :func:`synthetic_recording`; the subject is the model's.
    """
    u, y, ins, outs = synthetic_recording(model, duration_s, fs, **kw)  # type: ignore[arg-type]
    cfg = WelchConfig(fs=fs, nperseg=nperseg, noverlap=nperseg // 2)
    acc = CrossSpectralAccumulator(cfg, u.shape[1], y.shape[1])
    acc.push(u, y)
    tr = transmissibility(acc.estimate(), ins, outs)
    return FrfData.from_transmissibility(tr, source=source, subject=model.subject, welch=cfg)
