# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Model files: presets, exact round trip, refusal messages that name the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest
import yaml

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import (
    build_model,
    list_models,
    load_model_file,
    model_summary,
    save_model_file,
)

PRESETS = Path(__file__).resolve().parents[1] / 'config' / 'models'


def _same_matrices(a: object, b: object) -> None:
    for attr in ('mass', 'damping', 'stiffness', 'b_input', 's_q', 's_u'):
        assert_allclose(getattr(a, attr), getattr(b, attr), rtol=0, atol=0)


@pytest.mark.parametrize('name', list_models())
def test_one_preset_per_catalog_model_equals_nominal(name: str) -> None:
    path = PRESETS / f'{name}.yaml'
    doc = yaml.safe_load(path.read_text())
    assert doc['schema'] == 'wbv_ros.model/1' and doc['family'] == name
    for entry in doc['parameters'].values():
        assert set(entry) == {'value', 'unit', 'source'} and entry['source']
    model = load_model_file(path)
    _same_matrices(model, build_model(name))


@pytest.mark.parametrize('path', sorted(PRESETS.glob('*.yaml')), ids=lambda p: p.name)
def test_load_save_round_trip_is_exact(path: Path, tmp_path: Path) -> None:
    model = load_model_file(path)
    out = tmp_path / 'copy.yaml'
    save_model_file(model, out)
    assert out.read_text() == path.read_text()
    again = load_model_file(out)
    _same_matrices(model, again)
    assert again.params == model.params and again.options == model.options


def test_round_trip_of_a_modified_model(tmp_path: Path) -> None:
    model = build_model('supine_planar_litter', mass_kg=69.55, height_m=1.753,
                        overrides={'k1': 60000.0, 'delay_s': 0.005, 'px2_m': -0.17,
                                   'm1_kg': 6.0})
    first = tmp_path / 'a.yaml'
    second = tmp_path / 'b.yaml'
    save_model_file(model, first)
    loaded = load_model_file(first)
    save_model_file(loaded, second)
    assert first.read_text() == second.read_text()
    _same_matrices(model, loaded)
    assert loaded.delay_s == 0.005
    s1, s2 = model_summary(model), model_summary(loaded)
    assert s1 == s2


def test_thesis_table4_preset() -> None:
    model = load_model_file(PRESETS / 'seated_headneck_1dof_passive_thesis_table4.yaml')
    assert model.options['inertia'] == 'centroidal' and model.delay_s == 0.01
    assert abs(model.undamped_frequencies_hz()[0] - 1.199) < 0.005


def _write(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _preset_doc(name: str = 'supine_planar_rigid') -> dict:
    return yaml.safe_load((PRESETS / f'{name}.yaml').read_text())


@pytest.mark.parametrize('mutate,field', [
    (lambda d: d.update(schema='wbv_ros.model/9'), 'schema'),
    (lambda d: d.pop('schema'), 'schema'),
    (lambda d: d.update(family='supine_4d'), 'family'),
    (lambda d: d['subject'].update(mass_kg=-81.0), 'subject.mass_kg'),
    (lambda d: d['subject'].pop('height_m'), 'subject.height_m'),
    (lambda d: d['parameters'].pop('k1'), 'parameters.k1'),
    (lambda d: d['parameters']['k2'].update(value=-5.0), 'parameters.k2'),
    (lambda d: d['parameters']['k3'].update(value='stiff'), 'parameters.k3'),
    (lambda d: d['parameters']['kt1'].update(unit='N/mm'), 'parameters.kt1.unit'),
    (lambda d: d['parameters'].update(m1_kg={'value': -6.5, 'unit': 'kg', 'source': 'x'}),
     'parameters.m1_kg'),
    (lambda d: d['parameters'].update(zz={'value': 1.0, 'unit': '1', 'source': 'x'}),
     'parameters.zz'),
    (lambda d: d['options'].update(lb1x_reading='sideways'), 'options.lb1x_reading'),
    (lambda d: d['subject'].update(posture='seated'), 'subject'),
    (lambda d: d.update(extra=1), 'extra'),
])
def test_refusals_name_the_field(tmp_path: Path, mutate, field: str) -> None:
    doc = _preset_doc()
    mutate(doc)
    with pytest.raises(ModelError) as err:
        load_model_file(_write(tmp_path, doc))
    assert field in str(err.value)
    assert 'bad.yaml' in str(err.value)


def test_refuses_non_mapping_and_bad_yaml(tmp_path: Path) -> None:
    path = tmp_path / 'list.yaml'
    path.write_text('- 1\n- 2\n')
    with pytest.raises(ModelError, match='mapping'):
        load_model_file(path)
    path.write_text('schema: [unclosed\n')
    with pytest.raises(ModelError, match='YAML'):
        load_model_file(path)
    with pytest.raises(ModelError, match='cannot read'):
        load_model_file(tmp_path / 'missing.yaml')


def test_save_is_atomic_on_failure(tmp_path: Path) -> None:
    model = build_model('seated_headneck_1dof_passive')
    (tmp_path / 'afile').write_text('x')
    with pytest.raises(OSError):  # OutputError: the parent is a file
        save_model_file(model, tmp_path / 'afile' / 'm.yaml')
    assert [p.name for p in tmp_path.iterdir()] == ['afile']
    (tmp_path / 'old.yaml').write_text('old')

    def broken(*args, **kwargs):
        raise OSError(28, 'No space left on device')
    import wbv_ros.core.files as files
    real = files.os.replace
    files.os.replace = broken
    try:
        with pytest.raises(OSError, match='No space'):
            save_model_file(model, tmp_path / 'old.yaml')
    finally:
        files.os.replace = real
    assert (tmp_path / 'old.yaml').read_text() == 'old'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['afile', 'old.yaml']
    assert np.isfinite(model.mass).all()
