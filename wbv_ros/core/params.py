# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Parameters of the nodes, in one table, and their validation into core config objects.

The table is rclpy-free so that ``wbv-ros analyze --params-file`` reads the very YAML a node
runs with (``/**: ros__parameters:``) and validates it with the same :func:`pipeline_config`
that a node runs at start-up and on every runtime change.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.pipeline import PipelineConfig


@dataclass(frozen=True)
class Param:
    """One declared parameter: name, default, description and range."""

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False


TRANSMISSIBILITY_PARAMS: tuple[Param, ...] = (
    Param('segments', ['head', 'sternum', 'pelvis'],
          'Body segments; each has an IMU on body_topic with {segment} filled in'),
    Param('platform_topic', '/wbv/platform/imu', 'Platform (excitation) IMU topic',
          read_only=True),
    Param('body_topic', '/wbv/body/{segment}/imu', 'Body IMU topic pattern', read_only=True),
    Param('output_prefix', '/wbv/transmissibility', 'Prefix of the published topics',
          read_only=True),
    Param('fs_hz', 200.0, 'Common grid rate the streams are resampled to [Hz]', 10.0, 10000.0),
    Param('input_axes', ['x', 'y', 'z'], 'Platform axes used as inputs (multi-input H1)'),
    Param('output_axes', ['x', 'y', 'z'], 'Body axes used as outputs'),
    Param('welch.nperseg', 1024, 'Welch segment length [samples]', 16, 1 << 20),
    Param('welch.overlap', 0.5, 'Welch segment overlap (fraction of nperseg)', 0.0, 0.95),
    Param('welch.window', 'hann', 'Window (any scipy.signal.get_window name)'),
    Param('welch.detrend', 'constant', 'Per-segment detrend: constant, linear or none'),
    Param('welch.averaging', 'cumulative', 'cumulative, sliding or exponential'),
    Param('welch.n_sliding', 32, 'Segments in the sliding average', 1, 100000),
    Param('welch.tau_segments', 16.0, 'Exponential forgetting time constant [segments]',
          0.5, 1e6),
    Param('band_hz', [0.5, 20.0], 'Band for peaks and mean coherence [Hz]'),
    Param('align.max_bridge_s', 0.05, 'Longest hole bridged by interpolation [s]', 1e-4, 10.0),
    Param('align.gap_factor', 2.5, 'Interval/period ratio counted as a gap', 1.01, 1000.0),
    Param('align.saturation_mps2', 156.9, 'Clipping level (0 = off) [m/s^2]', 0.0, 1e5),
    Param('align.rate_tolerance', 0.2, 'Relative rate change that restarts the averages',
          0.001, 10.0),
    Param('align.max_lag_s', 30.0, 'Longest buffering while a stream is silent [s]', 0.1,
          3600.0),
    Param('publish_period_s', 0.5,
          'Minimum time between transmissibility updates [s]; an update goes out as soon as '
          'a new segment is averaged and this much time has passed', 0.0, 3600.0),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics health reports [s]', 0.05,
          3600.0),
)


def defaults(table: Sequence[Param]) -> dict[str, Any]:
    """Default value of every parameter."""
    return {p.name: p.default for p in table}


def load_params_file(path: Path, table: Sequence[Param],
                     node_names: Sequence[str] = ()) -> dict[str, Any]:
    """
    Read a ROS 2 parameter file (``/**:`` or ``<node>:`` → ``ros__parameters``).

    Nested keys are joined with dots (``welch: {nperseg: 1024}`` → ``welch.nperseg``). Keys
    not in ``table`` are refused, naming the key.
    """
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f'cannot read parameter file {path}: {err}') from err
    out = defaults(table)
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: not a ROS 2 parameter file (no mapping at the top)')
    known = {p.name for p in table}
    for node, body in doc.items():
        if node not in ('/**', *node_names) and not any(str(node).endswith('/' + n)
                                                        for n in node_names):
            continue
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ConfigError(f'{path}: {node} has no ros__parameters')
        for key, value in _flatten(body['ros__parameters']).items():
            if key in known:
                out[key] = value
            elif not key.startswith('qos_overrides.') and key != 'use_sim_time':
                raise ConfigError(f'{path}: unknown parameter {key!r}')
    return out


def _flatten(d: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f'{prefix}{k}'
        if isinstance(v, dict):
            out.update(_flatten(v, name + '.'))
        else:
            out[name] = v
    return out


def check_ranges(table: Sequence[Param], vals: Mapping[str, Any]) -> None:
    """Raise ConfigError for a value outside its declared range or of the wrong kind."""
    for p in table:
        v = vals[p.name]
        if isinstance(p.default, list) and not isinstance(v, (list, tuple)):
            raise ConfigError(f'{p.name}={v!r} must be a list')
        if p.lo is not None and p.hi is not None and not isinstance(p.default, (list, str)):
            if not isinstance(v, (int, float)) or not p.lo <= v <= p.hi:
                raise ConfigError(f'{p.name}={v!r} must be within [{p.lo}, {p.hi}]')


def pipeline_config(vals: Mapping[str, Any]) -> PipelineConfig:
    """
    Build and validate the pipeline configuration from parameter values.

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    check_ranges(TRANSMISSIBILITY_PARAMS, vals)
    nperseg = int(vals['welch.nperseg'])
    noverlap = int(round(float(vals['welch.overlap']) * nperseg))
    band = list(vals['band_hz'])
    if len(band) != 2:
        raise ConfigError(f'band_hz={band!r} must be [lo, hi]')
    return PipelineConfig(
        fs=float(vals['fs_hz']), segments=tuple(vals['segments']),
        input_axes=tuple(vals['input_axes']), output_axes=tuple(vals['output_axes']),
        nperseg=nperseg, noverlap=min(noverlap, nperseg - 1), window=str(vals['welch.window']),
        detrend=str(vals['welch.detrend']), averaging=str(vals['welch.averaging']),
        n_sliding=int(vals['welch.n_sliding']), tau_segments=float(vals['welch.tau_segments']),
        max_bridge_s=float(vals['align.max_bridge_s']),
        gap_factor=float(vals['align.gap_factor']),
        saturation_mps2=float(vals['align.saturation_mps2']),
        rate_tolerance=float(vals['align.rate_tolerance']),
        max_lag_s=float(vals['align.max_lag_s']), band_hz=(float(band[0]), float(band[1])))
