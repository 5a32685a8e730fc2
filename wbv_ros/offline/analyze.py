# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Offline analysis of recordings through the same pipeline the live node runs.

Streams are fed to :class:`~wbv_ros.core.pipeline.TransmissibilityPipeline` in stamp order
(chunks of ``chunk_s`` of stamp time, every stream in turn), as a live graph would deliver
them; the aligner makes the result independent of the chunking.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.pipeline import PipelineConfig, summarize, TransmissibilityPipeline
from wbv_ros.core.spectral import geometric_mean, Transmissibility
from wbv_ros.offline.bag import bag_topics, default_topics, ImuSeries, IMU_TYPE, \
    read_imu_streams

SCHEMA = 'wbv_ros.analysis/1'


def feed(pipeline: TransmissibilityPipeline, streams: Mapping[str, ImuSeries],
         chunk_s: float = 1.0) -> None:
    """Push whole recordings into ``pipeline`` in stamp order, ``chunk_s`` at a time."""
    starts = [int(s.t_ns.min()) for s in streams.values() if s.t_ns.size]
    ends = [int(s.t_ns.max()) for s in streams.values() if s.t_ns.size]
    if not starts:
        return
    step = int(chunk_s * 1e9)
    edges = np.arange(min(starts), max(ends) + step + 1, step, dtype=np.int64)
    # Bag order may hold stamps out of order: cut by position in the bag, not by sorting,
    # so the aligner sees the disorder and counts it.
    cuts = {}
    for name, s in streams.items():
        run_max = np.maximum.accumulate(s.t_ns) if s.t_ns.size else s.t_ns
        cuts[name] = np.searchsorted(run_max, edges, side='left')
    for k in range(edges.size - 1):
        for name, s in streams.items():
            a, b = cuts[name][k], cuts[name][k + 1]
            if b > a:
                pipeline.push(name, s.t_ns[a:b], s.acc[a:b])


def discover_segments(path: Path, overrides: Mapping[str, str], namespace: str = '/wbv'
                      ) -> tuple[list[str], dict[str, str]]:
    """
    Decide which body segments a bag holds.

    Segments come from ``overrides`` (role → topic from ``--topic``) when any body role is
    given there, else from the bag's ``/wbv/body/<segment>/imu`` topics.
    """
    topics = bag_topics(path)
    roles = dict(overrides)
    body = [r for r in roles if r != 'platform']
    if not body:
        prefix = f'{namespace}/body/'
        body = sorted(t[len(prefix):-len('/imu')] for t, ty in topics.items()
                      if t.startswith(prefix) and t.endswith('/imu') and ty == IMU_TYPE)
    if not body:
        imus = sorted(t for t, ty in topics.items() if ty == IMU_TYPE)
        raise BagError(f'{path}: no body IMU topic ({namespace}/body/<segment>/imu); Imu '
                       f'topics there: {", ".join(imus) or "none"} (map one with --topic '
                       f'head=/topic)')
    full = default_topics(body, namespace)
    full.update(roles)
    return body, full


def auto_fs(streams: Mapping[str, ImuSeries]) -> float:
    """Grid rate for ``--fs auto``: the slowest stream's median rate, to whole Hz."""
    rates = []
    for name, s in streams.items():
        if s.t_ns.size < 3:
            raise BagError(f'stream {name} has {s.t_ns.size} samples: too short to analyse')
        dt = np.diff(np.sort(s.t_ns))
        dt = dt[dt > 0]
        rates.append(1e9 / float(np.median(dt)))
    return float(round(min(rates)))


@dataclass
class RecordingResult:
    """Analysis of one recording."""

    path: str
    pipeline: TransmissibilityPipeline
    transmissibility: Transmissibility
    streams: dict[str, ImuSeries] = field(default_factory=dict)


def analyze_recording(path: Path, topics: Mapping[str, str], config: PipelineConfig,
                      chunk_s: float = 1.0) -> RecordingResult:
    """Read one bag and run the pipeline over it."""
    streams = read_imu_streams(path, topics)
    pipeline = TransmissibilityPipeline(config)
    feed(pipeline, streams, chunk_s)
    if not pipeline.ready:
        raise BagError(f'{path}: not one Welch segment of {config.nperseg} aligned samples '
                       f'({pipeline.samples} aligned); record longer or lower --nperseg')
    return RecordingResult(str(path), pipeline, pipeline.estimate(), streams)


def combine(results: Sequence[RecordingResult]) -> Transmissibility:
    """One transmissibility over recordings: the geometric mean (thesis Eq. 2.3)."""
    if len(results) == 1:
        return results[0].transmissibility
    trs = [r.transmissibility for r in results]
    f0 = trs[0].f
    if any(t.f.shape != f0.shape or not np.allclose(t.f, f0) for t in trs):
        raise ConfigError('recordings give different frequency grids: use one --fs for all')
    h1 = geometric_mean(np.stack([t.h1.transpose(1, 2, 0) for t in trs])).transpose(2, 0, 1)
    h2 = geometric_mean(np.stack([t.h2.transpose(1, 2, 0) for t in trs])).transpose(2, 0, 1)
    return Transmissibility(
        f=f0, h1=h1, h2=h2, coherence=np.mean([t.coherence for t in trs], axis=0),
        multiple_coherence=np.mean([t.multiple_coherence for t in trs], axis=0),
        n_averages=float(sum(t.n_averages for t in trs)),
        input_labels=trs[0].input_labels, output_labels=trs[0].output_labels,
        extra={'combined': 'geometric_mean', 'records': len(trs)})


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _floats(a: np.ndarray) -> list[float | None]:
    return [_finite(v) for v in np.asarray(a, dtype=float).tolist()]


def analysis_json(results: Sequence[RecordingResult], tr: Transmissibility,
                  config: PipelineConfig, comfort: Mapping[str, Any] | None = None
                  ) -> dict[str, Any]:
    """The ``wbv_ros.analysis/1`` document (DESIGN.md) for recordings and their estimate."""
    channels = []
    for s in summarize(tr, config.band_hz):
        j = tr.output_labels.index(s.output)
        i = tr.input_labels.index(s.input)
        channels.append({
            'output': s.output, 'input': s.input,
            'frequency_hz': _floats(tr.f),
            'h1_magnitude': _floats(np.abs(tr.h1[:, j, i])),
            'h1_phase_rad': _floats(np.angle(tr.h1[:, j, i])),
            'h2_magnitude': _floats(np.abs(tr.h2[:, j, i])),
            'coherence': _floats(tr.coherence[:, j, i]),
            'multiple_coherence': _floats(tr.multiple_coherence[:, j]),
            'peaks': [{'frequency_hz': p.frequency_hz, 'magnitude': p.magnitude}
                      for p in s.peaks],
            'mean_coherence': _finite(s.mean_coherence),
        })
    doc: dict[str, Any] = {
        'schema': SCHEMA,
        'recordings': [r.path for r in results],
        'welch': {'fs_hz': config.fs, 'nperseg': config.nperseg, 'noverlap': config.noverlap,
                  'window': config.window, 'detrend': config.detrend,
                  'averaging': config.averaging.value, 'n_averages': tr.n_averages},
        'combined': 'geometric_mean' if len(results) > 1 else 'none',
        'channels': channels,
        'health': {r.path: r.pipeline.health() for r in results},
        'config': config.as_dict(),
    }
    if comfort is not None:
        doc['comfort'] = dict(comfort)
    return doc
