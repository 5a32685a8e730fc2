# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The three HTML reports (analyze, identify, diagnose) opened in a real headless Chromium: they
load without console errors, every image loads, the key numbers on the page are the JSON's,
and the provenance names the input files by their SHA-256.

``WBV_REPORT_SHOTS=docs`` also saves a picture of each page (``docs/report_<kind>.png``, the
README's pictures).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import pytest

from wbv_ros.cli import main

REPO = Path(__file__).resolve().parents[1]


def _run(argv: list[Any]) -> int:
    with pytest.raises(SystemExit) as ex:
        main([str(a) for a in argv])
    return int(ex.value.code)


@pytest.fixture(scope='module')
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, dict, list]]:
    """kind -> (report directory, JSON document, input recordings)."""
    root = tmp_path_factory.mktemp('reports')
    out = {}
    bag = REPO / 'bags' / 'rig_head_mcap'
    assert _run(['analyze', bag, '--nperseg', '256', '--mass', '75', '--json', root / 'a.json',
                 '--report', root / 'analyze', '--quiet']) == 0
    out['analyze'] = (root / 'analyze', json.loads((root / 'a.json').read_text()), [bag])
    # identify: the quick settings of test_identify_cli on a 60 s simulated head-neck run
    hn = root / 'headneck'
    assert _run(['simulate', 'seated_headneck_2dof_passive', '--out', hn, '--duration', '60',
                 '--seed', '1']) == 0
    assert _run(['identify', hn, '--model', 'seated_headneck_2dof_passive', '--nperseg', '256',
                 '--free', 'k1,c1,k2,c2', '--json', root / 'i.json', '--report',
                 root / 'identify', '--quiet']) == 0
    out['identify'] = (root / 'identify', json.loads((root / 'i.json').read_text()), [hn])
    # diagnose: the 15 ms delay of test_diagnose_cli (30 s: enough to name it), one candidate
    dl = root / 'delay15'
    assert _run(['simulate', 'supine_planar_rigid', '--out', dl, '--set', 'delay_s=0.015',
                 '--duration', '30', '--seed', '3']) == 0
    assert _run(['diagnose', dl, '--model', 'supine_planar_rigid', '--effects', 'time_delay',
                 '--json', root / 'd.json', '--report', root / 'diagnose', '--quiet']) == 0
    out['diagnose'] = (root / 'diagnose', json.loads((root / 'd.json').read_text()), [dl])
    return out


def _open(page: Any, directory: Path, kind: str) -> str:
    """Load a report, check errors and images; return the page's visible text."""
    page.set_viewport_size({'width': 1000, 'height': 1250})
    page.goto((directory / 'index.html').as_uri(), wait_until='load')
    pngs = sorted(p.name for p in directory.glob('*.png'))
    imgs = page.evaluate('Array.from(document.images).map(i => [i.getAttribute("src"), '
                         'i.complete, i.naturalWidth])')
    assert sorted(src for src, _, _ in imgs) == pngs and pngs
    assert all(done and width > 0 for _, done, width in imgs), imgs
    assert page.errors == []
    text = page.inner_text('body')
    assert '`' not in text and page.locator('pre').count() == 0  # no markdown left over
    assert page.locator('table').count() >= 3
    shots = os.environ.get('WBV_REPORT_SHOTS')
    if shots:
        path = Path(shots) / f'report_{kind}.png'
        page.screenshot(path=str(path))
        try:  # a small picture for the README: 128 colours suffice for tables and plots
            from PIL import Image
            Image.open(path).convert('RGB').quantize(
                128, method=Image.Quantize.FASTOCTREE).save(path, optimize=True)
        except ImportError:
            pass
    return text


def _value(page: Any, key: str) -> tuple[str, float | None]:
    cell = page.locator(f'[data-key="{key}"]')
    assert cell.count() == 1, key
    raw = cell.get_attribute('data-value')
    return cell.inner_text().strip(), None if raw is None else float(raw)


def _check(page: Any, key: str, value: float, fmt: str) -> None:
    shown, raw = _value(page, key)
    assert shown == format(value, fmt), (key, shown, value)
    assert raw == pytest.approx(value, rel=1e-9), key


def _check_provenance(text: str, inputs: list[Path], command: str) -> None:
    files = [p for b in inputs for p in sorted(Path(b).iterdir()) if p.is_file()]
    assert files
    for f in files:
        assert hashlib.sha256(f.read_bytes()).hexdigest() in text, f
    assert f'wbv-ros {command}' in text and 'wbv_ros version' in text


def test_analyze_report(reports: dict, page: Any) -> None:
    directory, doc, inputs = reports['analyze']
    text = _open(page, directory, 'analyze')
    ch = next(c for c in doc['channels']
              if c['output'] == 'head.z' and c['input'] == 'platform.z')
    key = 'channels.head.z/platform.z'
    _check(page, f'{key}.peak_hz', ch['peaks'][0]['frequency_hz'], '.2f')
    _check(page, f'{key}.peak_magnitude', ch['peaks'][0]['magnitude'], '.2f')
    _check(page, f'{key}.mean_coherence', ch['mean_coherence'], '.3f')
    iso = ch['iso5982']
    _check(page, 'iso5982.rms_log_deviation', iso['rms_log_deviation'], '.3f')
    assert _value(page, 'iso5982.in_domain')[0] == ('yes' if iso['in_domain'] else 'no')
    for w in iso['warnings']:  # 0.97 m/s² is below the standard's 1-5 m/s²
        assert w in text
    assert any('outside 1-5 m/s²' in w for w in iso['warnings'])
    for loc, d in doc['comfort'].items():
        for a in 'xyz':
            _check(page, f'comfort.{loc}.aw.{a}', d['aw'][a], '.3g')
            _check(page, f'comfort.{loc}.vdv.{a}', d['vdv'][a], '.3g')
            _check(page, f'comfort.{loc}.crest_factor.{a}', d['crest_factor'][a], '.3g')
        _check(page, f'comfort.{loc}.vector_sum', d['vector_sum'], '.3g')
        _check(page, f'comfort.{loc}.a8', d['health']['a8'], '.3g')
        assert _value(page, f'comfort.{loc}.label')[0] == d['label']
    # the head's MTVV/a_w ratios in x and y exceed 1.5: the additional-methods flag says so
    flag = _value(page, 'comfort.head.additional_methods')[0]
    reasons = doc['comfort']['head']['additional_methods']['reasons']  # the meter's own words
    assert flag.startswith('advised') and reasons and all(r in flag for r in reasons)
    assert any(r.startswith('MTVV/a_w x') for r in reasons)
    _check_provenance(text, inputs, 'analyze')
    assert 'exposure time' in text and '10 s' in text


def test_identify_report(reports: dict, page: Any) -> None:
    directory, doc, inputs = reports['identify']
    text = _open(page, directory, 'identify')
    assert [p['name'] for p in doc['parameters']] == ['k1', 'c1', 'k2', 'c2']
    for p in doc['parameters']:
        _check(page, f"parameters.{p['name']}.value", p['value'], '.6g')
        _check(page, f"parameters.{p['name']}.se", p['se'], '.4g')
    _check(page, 'fit.chi2_per_residual', doc['fit']['chi2_per_residual'], '.3g')
    assert _value(page, 'stable')[0] == 'yes'
    _check_provenance(text, inputs, 'identify')


def test_diagnose_report(reports: dict, page: Any) -> None:
    directory, doc, inputs = reports['diagnose']
    text = _open(page, directory, 'diagnose')
    assert doc['verdict']['effect'] == 'time_delay'
    assert _value(page, 'verdict.effect')[0] == 'time_delay'
    assert doc['verdict']['summary'] in text
    acc = next(c for c in doc['candidates'] if c['accepted'])
    _check(page, 'candidates.time_delay.delay_s', acc['params']['delay_s']['value'], '.4g')
    assert abs(acc['params']['delay_s']['value'] - 0.015) < 1e-3
    _check(page, 'fit.after', doc['fit']['after'], '.3g')
    _check(page, 'fit.heldout_after', doc['fit']['heldout_after'], '.3g')
    _check_provenance(text, inputs, 'diagnose')
