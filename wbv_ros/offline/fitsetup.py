# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Recordings set up for a fit or a diagnosis: H1 of each bag (and of its held-out halves).

Shared by ``wbv-ros identify`` and ``wbv-ros diagnose``: each recording is read once through
:func:`~wbv_ros.offline.recording.body_recording` (mountings applied as ``analyze`` does) and
its transmissibility computed by the analysis pipeline; :func:`spectra` runs several
recordings in worker processes or on a Dask cluster.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from wbv_ros.core.frf import FrfData
from wbv_ros.core.models.model import BiodynamicModel

__all__ = ['model_axes', 'recording_frf', 'recording_frf_halves', 'spectra']


def model_axes(vals: dict[str, Any], model: BiodynamicModel, inputs_given: bool,
               outputs_given: bool) -> None:
    """
    Default Welch axes: the model's input and output axes (unless given on the command line).

    Parameters
    ----------
    vals : dict
        Transmissibility parameter values; ``input_axes`` / ``output_axes`` set in place.
    model : BiodynamicModel
        The template model.
    inputs_given, outputs_given : bool
        The user chose the axes (then they are kept).
    """
    if not inputs_given:
        vals['input_axes'] = sorted({lab.split('.')[1] for lab in model.input_labels})
    if not outputs_given:
        vals['output_axes'] = sorted({lab.split('.')[1] for lab in model.output_labels})


def recording_frf(bag: str, overrides: Any, vals: dict[str, Any]) -> FrfData:
    """
    H1 of one recording through the analysis pipeline (runs in a worker process).

    Parameters
    ----------
    bag : str
        Bag or plain accelerometer file.
    overrides : RecordingSource or dict
        How to read it (:class:`~wbv_ros.offline.recording.RecordingSource`: topics, columns,
        mounting, namespace), or just role -> topic (``--topic``).
    vals : dict
        Transmissibility parameter values (``--fs``, ``--nperseg``, ...).

    Returns
    -------
    FrfData
    """
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.recording import body_recording
    rec = body_recording(overrides, bag)  # one open, one read, in ISO axes
    config = A.recording_config(vals, rec.segments, rec.streams)
    res = A.analyze_streams(str(bag), rec.streams, config, comfort=False)
    return FrfData.from_transmissibility(res.transmissibility, source=str(bag), welch=config)


def spectra(bags: Sequence[str], overrides: Any, vals: dict[str, Any],
            scheduler: str | None, workers: int | None) -> list[FrfData]:
    """
    :func:`recording_frf` of every recording: in this process, a process pool, or on Dask.

    Parameters
    ----------
    bags : sequence of str
        Recordings.
    overrides, vals
        As :func:`recording_frf`.
    scheduler : str, optional
        Address of a Dask scheduler (needs ``dask.distributed``).
    workers : int, optional
        Worker processes (default: one per core, at most one per recording).

    Raises
    ------
    ConfigError
        Dask missing or the scheduler unreachable.
    """
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.offline.progress import bar
    if not bags:
        return []
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise ConfigError("--scheduler needs dask.distributed: pip install "
                              "'wbv_ros[dask]'") from None
        try:
            # distributed's Client has no annotations (an untyped call under strict mypy)
            client: Any = cast(Any, Client)(scheduler, timeout=20)
        except (OSError, TimeoutError) as err:
            raise ConfigError(f'--scheduler {scheduler}: cannot connect ({err})') from None
        try:
            futures = client.map(recording_frf, list(bags), [overrides] * len(bags),
                                 [vals] * len(bags), pure=False)
            return [fut.result() for fut in bar(futures, 'spectra', unit='rec')]
        finally:
            client.close()
    import os
    n = min(len(bags), workers or os.cpu_count() or 1)
    if n <= 1 or len(bags) == 1:
        return [recording_frf(b, overrides, vals) for b in bar(bags, 'spectra', unit='rec')]
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=n) as pool:
        return list(bar(pool.map(recording_frf, bags, [overrides] * len(bags),
                                 [vals] * len(bags)), 'spectra', len(bags), 'rec'))


def recording_frf_halves(bag: str, overrides: Any, vals: dict[str, Any]
                         ) -> tuple[FrfData, FrfData | None, FrfData | None, float,
                                    dict[str, Any]]:
    """
    Whole-record and half-record H1 of one bag, and its vibration magnitude.

    Parameters
    ----------
    bag : str
        Bag or plain accelerometer file.
    overrides : RecordingSource or dict
        How to read it (topics, columns, mounting, namespace), or just role -> topic
        (``--topic``).
    vals : dict
        Transmissibility parameter values (``--fs``, ``--nperseg``, ...).

    Returns
    -------
    (full, first, second, level, sensors)
        FrfData of the whole record and of the halves (None when a half is too short for
        one Welch segment), the platform vector-sum r.m.s. [m/s^2] and each sensor's
        mounting and gravity estimate (``read_recording``).
    """
    from wbv_ros.core.errors import BagError
    from wbv_ros.core.frf import midpoint_halves
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.bag import ImuSeries
    from wbv_ros.offline.recording import body_recording
    rec = body_recording(overrides, bag)
    segments, streams = rec.segments, rec.streams
    config = A.recording_config(vals, segments, streams)

    def frf(res: Any, source: str) -> FrfData:
        import dataclasses

        from wbv_ros.core.diagnose.cross import multi_input_rel_var
        d = FrfData.from_transmissibility(res.transmissibility, source=source, welch=config)
        cs = res.pipeline.cross_spectra()
        # the multi-input H1's own variance (right for cross channels and correlated inputs)
        rv = multi_input_rel_var(d.h, cs.gxx, cs.gyy, d.multiple_coherence, d.n_averages,
                                 d.overlap_factor)
        return dataclasses.replace(d, rel_var=rv)

    res = A.analyze_streams(str(bag), streams, config, comfort=False)
    full = frf(res, str(bag))
    plat = streams['platform'].acc
    level = float(np.sqrt(np.sum(np.var(plat, axis=0))))
    t0 = max(int(s.t_ns.min()) for s in streams.values())
    t1 = min(int(s.t_ns.max()) for s in streams.values())
    masks = dict(zip(streams, midpoint_halves([s.t_ns for s in streams.values()], (t0, t1))))
    halves: list[FrfData] = []
    for side in (0, 1):
        part = {}
        for name, s in streams.items():
            sel = masks[name][side]
            part[name] = ImuSeries(s.t_ns[sel], s.acc[sel], s.frame_id,
                                   None if s.record_ns is None else s.record_ns[sel])
        try:
            r = A.analyze_streams(str(bag), part, config, comfort=False)
        except BagError:
            return full, None, None, level, rec.sensors
        halves.append(frf(r, str(bag) + ('#a' if not halves else '#b')))
    return full, halves[0], halves[1], level, rec.sensors
