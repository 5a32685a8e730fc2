# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The report templates without a browser: the analyze page shows the comfort fields in both JSON
forms (before and after the overload / exposure-time / flag-reason fields), the ISO 5982 field
of ``analyze --json``, the provenance, and the templates ship as package data.
"""

from __future__ import annotations

import json
from pathlib import Path
import re

import pytest

from wbv_ros.cli import main
from wbv_ros.offline.report import additional_methods, AXIS_ROWS, format_duration, render_page

REPO = Path(__file__).resolve().parents[1]


def _entry(**extra: object) -> dict:
    d = {'posture': 'seated', 'weightings': {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'},
         'duration_s': 141.0, 'axes': ['x', 'y', 'z'],
         'aw': {'x': 0.118, 'y': 0.085, 'z': 0.182}, 'vector_sum': 0.233,
         'vdv': {'x': 0.9, 'y': 0.7, 'z': 1.22}, 'mtvv': {'x': 0.3, 'y': 0.2, 'z': 0.4},
         'crest_factor': {'x': 17.6, 'y': 6.1, 'z': 5.0},
         'label': 'not uncomfortable',
         'health': {'exposure_duration_s': 141.0, 'a8': 0.0153, 'a8_axis': 'z',
                    'vdv_exposure': 1.22, 'vdv_axis': 'z', 'eav_exceeded': False,
                    'elv_exceeded': False}}
    d.update(extra)
    return d


def _page(comfort: dict) -> str:
    prov = {'date': 'now', 'version': 'v', 'command': 'wbv-ros analyze x', 'files': [],
            'settings': [], 'exposure': None, 'platform': ''}
    return render_page('analyze.html', title='t', prov=prov, recordings=['x'], welch_line='',
                       channels=[], segment_figures=[], comfort=comfort, comfort_figures=[],
                       comfort_notes=[], axis_rows=AXIS_ROWS, extra=[])


def _cell(page: str, key: str) -> str:
    m = re.search(rf'data-key="{re.escape(key)}"[^>]*>([^<]*)<', page)
    assert m, key
    return m.group(1)


def test_comfort_table_today_per_criterion_flags() -> None:
    page = _page({'platform': _entry(additional_methods_advised={
        'crest_factor': {'x': True, 'y': False, 'z': False},
        'mtvv_ratio': {'x': False, 'y': False, 'z': False},
        'vdv_ratio': {'x': False, 'y': False, 'z': False}})})
    assert _cell(page, 'comfort.platform.crest_factor.x') == '17.6'
    assert 'crest factor &gt; 9 (x)' in page and 'advised' in page
    assert 'Overload' not in page and 'comfort.platform.overload' not in page
    assert 'exposure of 2.35 min (141 s)' in page


def test_comfort_table_with_overload_exposure_hours_and_flag_reason() -> None:
    e = _entry(overload={'x': False, 'y': False, 'z': True},
               additional_methods_advised={'advised': True,
                                           'reason': 'crest factor 17.6 > 9 on x'})
    e['health'] = dict(e['health'], exposure_duration_s=8 * 3600.0, a8=0.0123)
    page = _page({'platform': e, 'head': {'aw': {}, 'label': None, 'refused': 'too short'}})
    assert 'Overload (ISO 8041-1) on z' in page
    assert _cell(page, 'comfort.platform.overload.z') == 'yes'
    assert _cell(page, 'comfort.platform.overload.x') == 'no'
    assert 'exposure of 8 h (28800 s)' in page and _cell(page, 'comfort.platform.a8') == \
        '0.0123'
    assert 'crest factor 17.6 &gt; 9 on x' in page
    assert 'refused: too short' in page


def test_flag_forms_and_durations() -> None:
    assert additional_methods({})['known'] is False
    got = additional_methods({'additional_methods': {
        'advised': True, 'reasons': ['crest factor x 17.6 > 9']},
        'additional_methods_advised': {'crest_factor': {'x': True}}})
    assert got == {'known': True, 'advised': True, 'reasons': ['crest factor x 17.6 > 9']}
    assert additional_methods({'additional_methods_advised': False})['advised'] is False
    got = additional_methods({'additional_methods_advised': True,
                              'additional_methods_reason': 'mtvv_ratio_x'})
    assert got['advised'] and got['reasons'] == ['mtvv_ratio_x']
    assert format_duration(8 * 3600.0) == '8 h (28800 s)'
    assert format_duration(141.0) == '2.35 min (141 s)' and format_duration(10.0) == '10 s'


def test_analyze_json_has_iso5982_on_the_seated_head_z_channel(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = REPO / 'bags' / 'rig_head_mcap'
    for posture, extra in (('seated', ['--mass', '120']), ('standing', [])):
        js = tmp_path / f'{posture}.json'
        with pytest.raises(SystemExit) as ex:
            main(['analyze', str(bag), '--nperseg', '256', '--posture', posture,
                  '--json', str(js), *extra])
        assert ex.value.code == 0
        doc = json.loads(js.read_text())
        iso = {(c['output'], c['input']): c['iso5982'] for c in doc['channels']
               if 'iso5982' in c}
        if posture == 'standing':
            assert iso == {}
            continue
        assert list(iso) == [('head.z', 'platform.z')]
        d = iso[('head.z', 'platform.z')]
        # the rig's seated chain resonates near 4 Hz, as the mean curve does; the rig is
        # not a mean subject: ln deviation r.m.s. between 0.1 and 1.5
        assert 0.1 < d['rms_log_deviation'] < 1.5
        assert d['max_deviation'] >= d['rms_log_deviation']
        assert d['in_domain'] is False and d['mass_kg'] == 120.0
        assert any('120 kg outside 49-93 kg' in w for w in d['warnings'])
        assert 0.9 < d['level_rms_mps2'] < 1.05   # the rig: 1.0 m/s² r.m.s. on z, 0.5-20 Hz
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'seated.json'}" in out


def test_templates_are_package_data() -> None:
    text = (REPO / 'setup.py').read_text()
    assert "'offline/templates/*.html'" in text
    names = {p.name for p in (REPO / 'wbv_ros' / 'offline' / 'templates').glob('*.html')}
    assert {'base.html', 'macros.html', 'analyze.html', 'identify.html',
            'diagnose.html'} <= names
