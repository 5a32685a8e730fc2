# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``analyze``'s feeding: merged pushes give what chunk-by-chunk feeding gives.

Truth: the same streams fed one 1 s chunk at a time (``merge=1``, the reference of
:func:`wbv_ros.offline.analyze.feed`). Every counter of every stream, the aligned and
discarded samples, restarts and averages must be equal; the spectra equal to rounding (the
Welch sums group segments by push). The streams carry what the aligner judges by push: a
zero stamp early and late, a duplicate, a rate change, a silent stream that overflows the
other's buffer, a gap.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbv_ros.core.imu import ImuSeries
from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
from wbv_ros.core.rig import record, RigConfig
from wbv_ros.core.seat import InputSpectrum
from wbv_ros.offline.analyze import feed

T0_NS = 1_700_000_000 * 10 ** 9


@pytest.fixture(scope='module')
def clean() -> dict[str, ImuSeries]:
    body = RigConfig().body
    rec = record(RigConfig(seed=3, segments=('head',), body=body[:1]), 90.0, start_ns=T0_NS)
    return {k: ImuSeries(c.t_ns.copy(), c.acc.copy()) for k, c in rec.items()}


def _at(s: ImuSeries, t_s: float) -> int:
    return int(np.searchsorted(s.t_ns, T0_NS + int(t_s * 1e9)))


def _faulty(clean: dict[str, ImuSeries], fault: str) -> dict[str, ImuSeries]:
    head = clean['head']
    t, a = head.t_ns.copy(), head.acc.copy()
    if fault == 'zero_stamps':
        t[_at(head, 3.0)] = 0  # in the first pushes
        t[_at(head, 40.0)] = 0  # once the rate has settled
    elif fault == 'duplicate':
        t[_at(head, 50.0)] = t[_at(head, 50.0) - 1]
    elif fault == 'rate_change':  # a third of the rate from 45 s on
        keep = np.ones(t.size, bool)
        i = _at(head, 45.0)
        keep[i:] = (np.arange(t.size - i) % 3) == 0
        t, a = t[keep], a[keep]
    elif fault == 'silent':  # 40 s without a head message: the platform's buffer overflows
        keep = (t < T0_NS + int(30e9)) | (t > T0_NS + int(70e9))
        t, a = t[keep], a[keep]
    elif fault == 'early_gaps':  # holes of 2-6 periods while the rate settles
        keep = np.ones(t.size, bool)
        for k, at in enumerate(np.arange(0.5, 9.0, 0.5)):
            i = _at(head, at)
            keep[i:i + 1 + k % 5] = False
        t, a = t[keep], a[keep]
    elif fault == 'gap':  # 0.3 s lost: a break
        keep = (t < T0_NS + int(60e9)) | (t > T0_NS + int(60.3e9))
        t, a = t[keep], a[keep]
    return {'platform': clean['platform'], 'head': ImuSeries(t, a)}


def _fed(streams: dict[str, ImuSeries], merge: int
         ) -> tuple[TransmissibilityPipeline, InputSpectrum, int]:
    cfg = PipelineConfig(fs=200.0, nperseg=512, noverlap=256, segments=('head',))
    pipeline = TransmissibilityPipeline(cfg)
    spectrum = InputSpectrum(pipeline)
    pushes = 0
    push = pipeline.push

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        nonlocal pushes
        pushes += 1
        return push(*args, **kwargs)
    pipeline.push = counted  # type: ignore[method-assign]
    feed(pipeline, streams, merge=merge)
    spectrum.sync()
    return pipeline, spectrum, pushes


@pytest.mark.parametrize('fault', ['none', 'zero_stamps', 'duplicate', 'rate_change', 'silent',
                                   'early_gaps', 'gap'])
def test_merged_feeding_equals_chunk_by_chunk(clean, fault):
    streams = _faulty(clean, fault)
    ref, ref_spec, ref_pushes = _fed(streams, merge=1)
    got, got_spec, got_pushes = _fed(streams, merge=10)
    assert got.health() == ref.health()  # every counter, samples, restarts, averages
    assert got_pushes < 0.6 * ref_pushes  # merged where it could
    a, b = got.estimate(), ref.estimate()
    for name in ('h1', 'h2', 'coherence'):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * np.max(np.abs(y)))
    assert got_spec.ready == ref_spec.ready  # (a rate change restarts it: empty at the end)
    if ref_spec.ready:
        np.testing.assert_allclose(got_spec.gxx(), ref_spec.gxx(), rtol=1e-12)
    h = ref.health()['streams']['head']
    if fault == 'rate_change':
        assert h['rate_changes'] >= 1
    if fault == 'silent':
        assert ref.health()['streams']['platform']['overflow'] > 0
    if fault in ('zero_stamps', 'duplicate'):
        assert h['out_of_order'] + h['duplicates'] >= 1
