# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model files (``config/models/*.yaml``, schema ``wbv_ros.model/1``).

A model file names a catalog structure (``family``), the subject, the structural options and
the parameters that are not derived from the subject, each with unit and provenance::

    schema: wbv_ros.model/1
    name: supine_planar_litter
    family: supine_planar_litter
    subject: {mass_kg: 81.0, height_m: 1.82, posture: supine}
    options: {lb1x_reading: stature, litter_mu: table14, delay_s: 0.0, pade_order: 4}

Parameters
----------
      k1: {value: 55448.23, unit: N/m, source: Wang 2012 Table 13}
    provenance: {source: ..., notes: [...]}
    fit: null

Subject-derived quantities (segment masses, inertias, lengths) are recomputed on load unless
the file gives them explicitly. ``load_model_file`` followed by ``save_model_file`` reproduces
the file byte for byte when it was written by ``save_model_file``.
"""

from __future__ import annotations

import dataclasses
import os
import re
from typing import Any

import yaml

from wbv_ros.core.errors import ConfigError, ModelError
from wbv_ros.core.files import atomic_write_text, read_yaml
from wbv_ros.core.models.catalog import build_model, list_models
from wbv_ros.core.models.model import BiodynamicModel, Parameter

__all__ = ['load_model_file', 'model_from_dict', 'model_to_dict', 'save_model_file', 'SCHEMA']

SCHEMA = 'wbv_ros.model/1'
_TOP_KEYS = ('schema', 'name', 'family', 'description', 'subject', 'options', 'parameters',
             'provenance', 'fit')


class _Dumper(yaml.SafeDumper):  # type: ignore[misc]  # PyYAML ships no types
    """Safe dumper writing each parameter entry on one line (flow style)."""


def _represent_dict(dumper: yaml.SafeDumper, data: dict[str, Any]) -> yaml.Node:
    flow = set(data) == {'value', 'unit', 'source'} or (
        bool(data) and all(not isinstance(v, (dict, list)) for v in data.values())
        and set(data) <= {'mass_kg', 'height_m', 'posture'})
    return dumper.represent_mapping('tag:yaml.org,2002:map', data, flow_style=flow)


_Dumper.add_representer(dict, _represent_dict)


def model_to_dict(model: BiodynamicModel) -> dict[str, Any]:
    """
    Return the model-file mapping of a model (only non-derived parameters).

    Returns
    -------
    dict
        Keys in file order: schema, name, family, subject, options, parameters, provenance,
        fit.
    """
    params = {k: {'value': p.value, 'unit': p.unit, 'source': p.source}
              for k, p in model.params.items() if not p.derived}
    prov = dict(model.provenance)
    prov.setdefault('source', 'Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md')
    prov.setdefault('notes', list(model.notes))
    fit = prov.pop('fit', None)
    return {
        'schema': SCHEMA,
        'name': model.name,
        'family': model.family,
        'subject': {'mass_kg': float(model.subject['mass_kg']),
                    'height_m': float(model.subject['height_m']),
                    'posture': model.subject['posture']},
        'options': dict(model.options),
        'parameters': params,
        'provenance': prov,
        'fit': fit,
    }


def save_model_file(model: BiodynamicModel, path: str | os.PathLike[str]) -> None:
    """
    Write a model file atomically (a temporary file renamed into place).

    Parameters
    ----------
    model : BiodynamicModel
        Model to write.
    path : path-like
        Destination ``.yaml``.
    """
    text = yaml.dump(model_to_dict(model), Dumper=_Dumper, sort_keys=False,
                     default_flow_style=False, allow_unicode=True, width=99)
    atomic_write_text(path, text)


def load_model_file(path: str | os.PathLike[str]) -> BiodynamicModel:
    """
    Read, validate and build a model file.

    Raises
    ------
    ModelError
        Unreadable YAML, wrong schema, unknown family, missing or malformed fields,
        non-physical values, unit mismatch, unknown or missing parameters. The message
        starts with the file name and names the offending field.
    """
    src = str(path)
    try:
        doc = read_yaml(path)
    except ConfigError as err:
        raise ModelError(str(err)) from None
    try:
        return model_from_dict(doc)
    except ModelError as err:
        raise ModelError(f'{src}: {err}') from err


def _require(doc: dict[str, Any], key: str, kind: type | tuple[type, ...],
             where: str = '') -> Any:
    if key not in doc:
        raise ModelError(f'missing field {where + key!r}')
    val = doc[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not isinstance(val, kinds) or (isinstance(val, bool) and bool not in kinds):
        names = ' or '.join(k.__name__ for k in kinds)
        raise ModelError(f'field {where + key!r} must be {names}, got {val!r}')
    return val


def model_from_dict(doc: Any) -> BiodynamicModel:
    """
    Build a model from a parsed model-file mapping (see ``load_model_file``).

    Raises
    ------
    ModelError
        As ``load_model_file`` (without the file name).
    """
    if not isinstance(doc, dict):
        raise ModelError('top level must be a mapping')
    schema = _require(doc, 'schema', str)
    if schema != SCHEMA:
        raise ModelError(f"field 'schema' must be {SCHEMA!r}, got {schema!r}")
    unknown = [k for k in doc if k not in _TOP_KEYS]
    if unknown:
        raise ModelError(f'unknown field {unknown[0]!r}')
    family = _require(doc, 'family', str)
    if family not in list_models():
        raise ModelError(f"field 'family': unknown model family {family!r}; "
                         f'catalog: {list_models()}')
    name = doc.get('name', family)
    if not isinstance(name, str) or not name:
        raise ModelError(f"field 'name' must be a non-empty string, got {name!r}")
    subject = _require(doc, 'subject', dict)
    for key in ('mass_kg', 'height_m'):
        val = _require(subject, key, (int, float), 'subject.')
        if val <= 0:
            raise ModelError(f"field 'subject.{key}' must be positive, got {val!r}")
    posture = subject.get('posture')
    if posture is not None and not isinstance(posture, str):
        raise ModelError(f"field 'subject.posture' must be a string, got {posture!r}")
    options = doc.get('options') or {}
    if not isinstance(options, dict):
        raise ModelError(f"field 'options' must be a mapping, got {options!r}")
    params = _require(doc, 'parameters', dict)
    values: dict[str, Any] = {}
    for key, entry in params.items():
        where = f'parameters.{key}'
        if not isinstance(entry, dict):
            raise ModelError(f'field {where!r} must be a mapping with value, unit, source')
        _require(entry, 'value', (int, float), where + '.')
        val = entry['value']
        _require(entry, 'unit', str, where + '.')
        if key in options:
            raise ModelError(f'field {where!r} is also given as an option')
        values[key] = val
    overrides = {**options, **values}
    try:
        model = build_model(family, float(subject['mass_kg']), float(subject['height_m']),
                            posture, overrides, model_name=name)
    except ModelError as err:
        raise ModelError(_field_hint(str(err), params, options)) from err
    new_params: dict[str, Parameter] = {}
    for key, par in model.params.items():
        if key in params:
            entry = params[key]
            if entry['unit'] != par.unit:
                raise ModelError(f"field 'parameters.{key}.unit' must be {par.unit!r}, got "
                                 f"{entry['unit']!r}")
            new_params[key] = dataclasses.replace(par, source=str(entry.get('source', '')),
                                                  derived=False)
        elif not par.derived:
            raise ModelError(f"missing parameter 'parameters.{key}' ({par.description}, "
                             f'{par.unit})')
        else:
            new_params[key] = par
    prov = doc.get('provenance') or {}
    if not isinstance(prov, dict):
        raise ModelError(f"field 'provenance' must be a mapping, got {prov!r}")
    prov = dict(prov)
    if doc.get('fit') is not None:
        prov['fit'] = doc['fit']
    return dataclasses.replace(model, params=new_params, provenance=prov)


def _field_hint(msg: str, params: dict[str, Any], options: dict[str, Any]) -> str:
    found = re.search(r"'([^']+)'", msg)
    key = found.group(1) if found else ''
    if key in params:
        return f"field 'parameters.{key}': {msg}"
    if key in options:
        return f"field 'options.{key}': {msg}"
    if 'subject' in msg or 'posture' in msg:
        return f"field 'subject': {msg}"
    return msg
