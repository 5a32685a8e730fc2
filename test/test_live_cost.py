# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The live nodes' cost cuts (issue 14) keep the numbers: old and new code paths side by side.

* the rate tracker's window median from a sorted list equals the former ``np.median`` of the
  window, decision by decision (the former tracker is kept here as the reference);
* the comfort node's block decoder equals the per-message Imu codec, malformed messages and
  both byte orders included;
* the accumulator's ``version`` changes exactly when its estimate can;
* ``InputSpectrum`` follows the pipeline's breaks and restarts at the event: its segments are
  the pipeline's own (its Gxx equals the diagonal of the pipeline's Gxx, an independent
  accumulator of the same blocks) for any block split, which the former follow-up after the
  whole push was not.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from wbv_ros.core.align import _RateTracker, RATE_CONFIRM_S, RATE_MAX_GROUPS, RATE_SPAN_S
from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
from wbv_ros.core.seat import InputSpectrum, weighted_transmissibilities
from wbv_ros.core.spectral import CrossSpectralAccumulator, WelchConfig
from wbv_ros.offline.imucodec import encode, ImuMessage

T0 = 1_700_000_000 * 10 ** 9


@dataclass
class _FormerTracker:
    """The rate tracker before issue 14 (np.median of the window at every group)."""

    meds: list[float] = field(default_factory=list)
    durs: list[int] = field(default_factory=list)
    span_ns: int = 0
    settled: bool = False
    off_ns: int = 0
    off_groups: int = 0

    def add(self, med: float, dur: int, nominal: float | None, tol: float
            ) -> tuple[float, bool]:
        self.meds.append(med)
        self.durs.append(dur)
        self.span_ns += dur
        span = int(RATE_SPAN_S * 1e9)
        while len(self.meds) > 1 and (self.span_ns - self.durs[0] >= span
                                      or len(self.meds) > RATE_MAX_GROUPS):
            self.span_ns -= self.durs.pop(0)
            self.meds.pop(0)
        wmed = float(np.median(self.meds))
        if nominal is None or not self.settled:
            self.settled = self.span_ns >= span and len(self.meds) >= 3
            return wmed, False
        if abs(wmed / nominal - 1.0) <= tol:
            self.off_ns = self.off_groups = 0
            return nominal, False
        self.off_ns += dur
        self.off_groups += 1
        if self.off_ns < RATE_CONFIRM_S * 1e9:
            return nominal, False
        keep = max(1, self.off_groups)
        self.meds, self.durs = self.meds[-keep:], self.durs[-keep:]
        self.span_ns = sum(self.durs)
        self.off_ns = self.off_groups = 0
        return float(np.median(self.meds)), True


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_rate_tracker_decisions_equal_the_former_np_median(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # 1 kHz groups of 64 with jitter, ties (integer medians), wander and two sustained
    # changes (1 kHz -> 700 Hz -> 1.3 kHz), as the aligner and the loss counter see them
    periods = np.concatenate([np.full(400, 1e6), np.full(300, 1e6 / 0.7),
                              np.full(300, 1e6 / 1.3)])
    periods *= 1.0 + 0.15 * np.sin(np.arange(periods.size) / 40.0)
    meds = np.round(periods * (1 + 1e-3 * rng.standard_normal(periods.size)))
    meds[rng.random(meds.size) < 0.2] = 1e6  # repeated values: ties in the sorted window
    new, old = _RateTracker(), _FormerTracker()
    nom_new = nom_old = None
    changes = 0
    for med in meds:
        dur = int(64 * med)
        nom_new, ch_new = new.add(float(med), dur, nom_new, 0.2)
        nom_old, ch_old = old.add(float(med), dur, nom_old, 0.2)
        assert (nom_new, ch_new) == (nom_old, ch_old)  # bit for bit: the same median
        changes += ch_new
    assert changes == 2
    assert new.ordered == sorted(new.meds) and new.meds == old.meds


def _raw(t_ns: int, acc: tuple[float, float, float], frame: str = 'imu',
         little: bool = True) -> bytes:
    return encode(ImuMessage(t_ns, frame, linear_acceleration=acc), little)


def test_block_decoder_equals_the_per_message_codec() -> None:
    from wbv_ros.nodes.messages import imu_block as decode_block, imu_sample
    rng = np.random.default_rng(4)
    acc = [tuple(v) for v in rng.standard_normal((50, 3)).tolist()]
    t = [T0 + 1_000_000 * k + int(rng.integers(0, 999)) for k in range(50)]
    same = [_raw(tk, a, 'head_imu') for tk, a in zip(t, acc)]
    blocks = {
        'one sensor (fast path)': same,
        'frames differ': [_raw(tk, a, 'head_imu' if k % 3 else 'x') for k, (tk, a)
                          in enumerate(zip(t, acc))],
        'big-endian among them': [_raw(tk, a, little=k % 4 != 1) for k, (tk, a)
                                  in enumerate(zip(t, acc))],
        'malformed among them': same[:10] + [b'\x00\x01\x00\x00junk'] + same[10:30]
        + [same[30][:-9]] + same[30:],
        'empty frame_id': [_raw(tk, a, '') for tk, a in zip(t, acc)],
    }
    for what, raws in blocks.items():
        good, bad = [], []
        for i, r in enumerate(raws):
            try:
                good.append(imu_sample(r))
            except Exception:  # noqa: BLE001 -- what the node's guard counted
                bad.append(i)
        got = decode_block(raws)
        assert got.t_ns.dtype == np.int64, what
        assert got.t_ns.tolist() == [g[0] for g in good], what
        assert got.acc.tolist() == [list(g[1:]) for g in good], what
        assert got.bad.tolist() == bad, what
    assert decode_block(same).frame_id == 'head_imu'
    assert decode_block(blocks['empty frame_id']).frame_id == ''


def test_accumulator_version_changes_exactly_with_the_estimate() -> None:
    acc = CrossSpectralAccumulator(WelchConfig(fs=100.0, nperseg=64, noverlap=32), 1, 1)
    rng = np.random.default_rng(1)
    seen = [acc.version]
    acc.push(rng.standard_normal((40, 1)), rng.standard_normal((40, 1)))  # partial only
    assert acc.version == seen[-1]
    acc.push(rng.standard_normal((40, 1)), rng.standard_normal((40, 1)))  # one segment
    assert acc.version != seen[-1]
    seen.append(acc.version)
    before = acc.estimate()
    acc.discard_partial()  # the estimate is unchanged: so is the version
    assert acc.version == seen[-1]
    np.testing.assert_array_equal(acc.estimate().gxy, before.gxy)
    acc.reset()
    assert acc.version not in seen  # never back to an old value
    seen.append(acc.version)
    acc.push(rng.standard_normal((64, 1)), rng.standard_normal((64, 1)))
    assert acc.version not in seen


def _streams_with_break_and_rate_change() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Platform + body at 400 Hz: a 0.4 s hole at 7 s, 400 -> 250 Hz on both from 14 s."""
    rng = np.random.default_rng(7)
    ts = np.concatenate([np.arange(0, 14.0, 1 / 400), np.arange(14.0, 36.0, 1 / 250)])
    t = T0 + np.round(ts * 1e9).astype(np.int64)
    keep = (ts < 7.0) | (ts > 7.4)
    x = rng.standard_normal((ts.size, 3))
    y = 1.5 * x + 0.2 * rng.standard_normal((ts.size, 3))
    g = np.array([0.0, 0.0, 9.81])
    return {'platform': (t[keep], x[keep] + g), 'body': (t[keep] + 70_000, y[keep] + g)}


def _pipe() -> tuple[TransmissibilityPipeline, InputSpectrum]:
    cfg = PipelineConfig(fs=200.0, segments=('body',), nperseg=256, noverlap=128,
                         band_hz=(0.5, 20.0))
    pipe = TransmissibilityPipeline(cfg)
    return pipe, InputSpectrum(pipe)


@pytest.mark.parametrize('block', [37, 400, 100_000])
def test_input_spectrum_follows_breaks_and_restarts_at_the_event(block: int) -> None:
    s = _streams_with_break_and_rate_change()
    pipe, spec = _pipe()
    n = s['platform'][0].size
    for a in range(0, n, block):  # interleaved blocks, as the node pushes them
        for name in ('platform', 'body'):
            t, v = s[name]
            pipe.push(name, t[a:a + block], v[a:a + block])
        spec.sync()
    h = pipe.health()
    assert h['streams']['platform']['breaks'] >= 1 and h['restarts'] >= 1  # both happened
    assert spec.ready
    # the pipeline's own Gxx (its accumulator of the same blocks) is the truth
    want = np.real(np.einsum('kii->ki', pipe.cross_spectra().gxx))
    np.testing.assert_allclose(spec.gxx(), want, rtol=1e-12, atol=0.0)
    # and every split gives the one-push estimate
    one, one_spec = _pipe()
    for name in ('platform', 'body'):
        one.push(name, *s[name])
    one_spec.sync()
    np.testing.assert_allclose(spec.gxx(), one_spec.gxx(), rtol=1e-12, atol=0.0)
    w = {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}
    got = weighted_transmissibilities(pipe.estimate(), spec.gxx(), w)
    ref = weighted_transmissibilities(one.estimate(), one_spec.gxx(), w)
    assert got == pytest.approx(ref, rel=1e-12)
    assert got['body.z'] == pytest.approx(1.5, rel=0.02)  # and it is the body/platform gain
