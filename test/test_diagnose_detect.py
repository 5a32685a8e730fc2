# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Detection stage of the diagnosis: the likelihood-ratio test nests the base structure.

On bags the re-fitted base carries nuisance parameters (each body stream's clock-sync offset
within the tolerance, its |H| within the resampling margin). A candidate must carry them too,
otherwise its fit can be worse than the base's although its element explains a real
deviation, and the likelihood-ratio statistic is clipped at 0 (every candidate of the
independent suite read 0 before).
"""

from __future__ import annotations

from functools import lru_cache
import json

import pytest

from wbv_ros.core.diagnose import diagnose, verdict as V
from wbv_ros.core.diagnose.candidates import candidate_structures
from wbv_ros.core.diagnose.objective import fit_structure
from wbv_ros.core.fit.synthetic import synthetic_recording
from wbv_ros.core.frf import frf_with_halves
from wbv_ros.core.models import build_model

NAME = 'supine_planar_rigid'


@lru_cache(maxsize=None)
def _context() -> V._Context:
    truth = build_model(NAME)
    u, y, ins, outs = synthetic_recording(truth, 60.0, 100.0, seed=3, output_noise=0.4)
    full, a, b = frf_with_halves(u, y, 100.0, 256, ins, outs, source='clean:3',
                                 subject=truth.subject)
    return V._set_up(build_model(NAME), [full], None, (0.5, 20.0), [(a, b)], None, True,
                     0.3, 0.01, 0, True)


def test_candidates_carry_the_base_nuisances() -> None:
    ctx = _context()
    nuis = {e.name for e in ctx.base_struct.extras}
    assert nuis and all(n.startswith(V._NUISANCE_PREFIXES) for n in nuis)
    structs = {s.label: V._nested(s, ctx) for s in candidate_structures(
        ctx.fam, ctx.passive, ctx.pairs, ctx.levels, True)[0]}
    off = structs['sensor_offset']
    assert nuis <= {e.name for e in off.extras}
    assert [e.name for e in V._own_extras(off)] == ['px1_m', 'px2_m', 'px3_m']
    # a stream latency of its own replaces that stream's sync offset (not both)
    lat = structs['time_delay@sensor']
    names = {e.name for e in lat.extras}
    assert not {n for n in names if n.startswith('sync_')}
    assert {n for n in nuis if n.startswith('resample_')} <= names
    assert len(V._own_extras(lat)) == len(lat.latency)


@pytest.mark.parametrize('label', ['sensor_offset', 'time_delay@sensor'])
def test_nested_candidate_never_fits_worse_than_the_base(label: str) -> None:
    # both start where the element is absent (zero offset; latency = the base's sync), so a
    # nested fit can only lower the chi-square; the likelihood-ratio statistic is >= 0 by
    # construction, not by clipping
    ctx = _context()
    st = {s.label: s for s in candidate_structures(
        ctx.fam, ctx.passive, ctx.pairs, ctx.levels, True)[0]}[label]
    fc = fit_structure(V._nested(st, ctx), ctx.recs, ctx.passive, ctx.start, ctx.template)
    assert fc.chi2 <= ctx.base.chi2 * (1.0 + 1e-9)
    cand = V._test_candidate(ctx, V._nested(st, ctx), fc)
    assert cand.evidence.n_params == len(V._own_extras(st))
    assert cand.evidence.lrt_statistic is not None and cand.evidence.lrt_statistic >= 0.0


def test_document_states_the_detection_margins() -> None:
    # a clean recording: the scan's largest score below its threshold and the strongest
    # candidate's Holm p above alpha, both written so a control's margin can be read off
    truth = build_model(NAME)
    u, y, ins, outs = synthetic_recording(truth, 60.0, 100.0, seed=3, output_noise=0.4)
    full, a, b = frf_with_halves(u, y, 100.0, 256, ins, outs, source='clean:3',
                                 subject=truth.subject)
    d = diagnose(NAME, [full], halves=[(a, b)], effects=['sensor_offset', 'time_delay'],
                 resampled=True)
    det = json.loads(json.dumps(d.to_dict()))['fit']['detection']
    assert d.effect == 'none', d.summary
    assert 0.0 < det['scan_max_z'] < det['scan_threshold']
    assert det['lrt_best'] in ('sensor_offset', 'time_delay', 'time_delay@sensor')
    assert det['alpha'] <= det['lrt_p_holm'] <= 1.0 and det['lrt_statistic'] >= 0.0
    assert det['lrt_delta_bic'] < det['bic_accept'] and det['lrt_n_params'] in (1, 3)
