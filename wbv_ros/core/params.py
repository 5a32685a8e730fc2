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

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.pipeline import PipelineConfig
from wbv_ros.core.plotbins import plot_settings
from wbv_ros.core.spectral import parse_averaging, WelchConfig

__all__ = ['check_band', 'check_ranges', 'comfort_config', 'COMFORT_PARAMS',
           'DEFAULT_FLOAT_TOPICS', 'defaults', 'diagnosis_config', 'DIAGNOSIS_PARAMS',
           'DiagnosisConfig', 'load_node_params', 'load_params_file', 'MOUNTING_PARAMS', 'Param',
           'pipeline_config', 'RIG_PARAMS', 'TRANSMISSIBILITY_PARAMS']


@dataclass(frozen=True)
class Param:
    """One declared parameter: name, default, description and range."""

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False


MOUNTING_PARAMS: tuple[Param, ...] = (
    Param('mounting', '', "Orientation of IMUs in the ISO 2631-1 axes (wbv_ros.core.mounting): "
          "'location=roll,pitch,yaw' [deg, static_transform_publisher order] or "
          "'location=quat:x,y,z,w', several separated by ';' (e.g. 'head=0,90,0; "
          "platform=180,0,0'); '' = every IMU aligned, nothing rotated"),
    Param('gravity.window_s', 10.0, 'Rest window from the first sample of each IMU over which '
          'gravity (tilt, gain) is estimated for /diagnostics [s]; 0 = every sample', 0.0,
          1e6),
)
"""Sensor mounting, shared by every node that reads IMUs (appended to their tables)."""

TRANSMISSIBILITY_PARAMS: tuple[Param, ...] = (
    Param('segments', ['head', 'sternum', 'pelvis'],
          'Body segments; each has an IMU on body_topic with {segment} filled in'),
    Param('platform_topic', 'platform/imu', 'Platform (excitation) IMU topic',
          read_only=True),
    Param('body_topic', 'body/{segment}/imu', 'Body IMU topic pattern', read_only=True),
    Param('output_prefix', 'transmissibility', 'Prefix of the published topics',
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
    Param('stale_s', 3.0, 'A stream silent for longer than this is WARN (stale) on '
          '/diagnostics [s]', 0.01, 3600.0),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics health reports [s]', 0.05,
          3600.0),
    # Plotting topics for Foxglove / PlotJuggler (wbv_ros/core/plotbins.py).
    Param('plot.enabled', True, 'Also publish <prefix>/spectrum/<out>/<in> (band, full '
          'resolution) and <prefix>/bins/<out>/<in> (log-binned) per channel'),
    Param('plot.bins', 100, 'Most log-spaced bins on <prefix>/bins/... (PlotJuggler skips '
          'arrays over 100 elements by default)', 2, 500),
    Param('plot.band_hz', [0.5, 30.0], 'Band of the plotting topics [Hz] (upper edge '
          'clipped to fs/2)'),
    *MOUNTING_PARAMS,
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
    from wbv_ros.core.files import read_yaml
    doc = read_yaml(path)
    out = defaults(table)
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: not a ROS 2 parameter file (no mapping at the top)')
    known = {p.name for p in table}
    for node, body in doc.items():
        if node not in ('/**', *node_names) and not any(str(node).endswith('/' + n)
                                                        for n in node_names):
            continue
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ConfigError(f'{path}: {node} has no ros__parameters mapping')
        for key, value in _flatten(body['ros__parameters']).items():
            if key in known:
                out[key] = value
            elif not key.startswith('qos_overrides.') and key != 'use_sim_time':
                raise ConfigError(f'{path}: unknown parameter {key!r}')
    return out


_IGNORED_KEYS = ('use_sim_time',)


def load_node_params(path: Path, tables: Mapping[str, Sequence[Param]]
                     ) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """
    Read a ROS 2 parameter file with sections for several nodes, as ``ros2 run`` would.

    A section named after a node (``wbv_comfort:``, or ``/ns/wbv_comfort:``) goes to that
    node; keys it does not declare are refused, naming the key. A ``/**:`` section goes to
    every node of ``tables`` that declares all of its keys (a file written for one node,
    such as config/comfort.yaml, is that node's); if none declares all of them, each key
    goes to the nodes that declare it, and a key no node declares is refused. Sections of
    other nodes are ignored with a note. Nested keys are joined with dots.

    Parameters
    ----------
    path : Path
        The YAML file.
    tables : mapping
        Node name -> its parameter table.

    Returns
    -------
    (dict, list of str)
        Node name -> values (defaults, then the file's), and notes (ignored sections).

    Raises
    ------
    ConfigError
        Unreadable file, a section without ``ros__parameters``, or an unknown key.
    """
    from wbv_ros.core.files import read_yaml
    doc = read_yaml(path)  # bounded safe loader, one-line errors
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: not a ROS 2 parameter file (no mapping at the top)')
    out = {node: defaults(table) for node, table in tables.items()}
    known = {node: {p.name for p in table} for node, table in tables.items()}
    notes: list[str] = []
    for section, body in doc.items():
        section = str(section)
        names = [n for n in tables if section == n or section.endswith('/' + n)]
        if section != '/**' and not names:
            notes.append(f'{path}: section {section!r} ignored (not one of '
                         f'{", ".join(tables)})')
            continue
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ConfigError(f'{path}: {section} has no ros__parameters mapping')
        items = {k: v for k, v in _flatten(body['ros__parameters']).items()
                 if not k.startswith('qos_overrides.') and k not in _IGNORED_KEYS}
        if section == '/**':
            names = [n for n in tables if set(items) <= known[n]]
            if not names:
                names = list(tables)
                unknown = [k for k in items if not any(k in known[n] for n in names)]
                if unknown:
                    raise ConfigError(f'{path}: unknown parameter {unknown[0]!r} (no node of '
                                      f'{", ".join(tables)} declares it)')
        for node in names:
            for key, value in items.items():
                if key in known[node]:
                    out[node][key] = value
                elif section != '/**':
                    raise ConfigError(f'{path}: {section}: unknown parameter {key!r} of '
                                      f'{node}')
    return out, notes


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
        # Runtime values of array parameters arrive as array.array: any sequence will do.
        if isinstance(p.default, list) and (isinstance(v, str) or not isinstance(v, Sequence)):
            raise ConfigError(f'{p.name}={v!r} must be a list')
        if p.lo is not None and p.hi is not None and not isinstance(p.default, (list, str)):
            if not isinstance(v, (int, float)) or not p.lo <= v <= p.hi:
                raise ConfigError(f'{p.name}={v!r} must be within [{p.lo}, {p.hi}]')


def check_band(band: Any, name: str | None = None) -> tuple[float, float]:
    """
    Check a band ``[lo, hi]`` [Hz]: two finite numbers with ``0 <= lo < hi``.

    Raises
    ------
    ConfigError
        Naming ``name`` (default ``band_hz=<value>``): not two numbers (``[a, b]``, one
        value, three values), not finite, or not ``0 <= lo < hi``.
    """
    import math
    from numbers import Real
    ok = (isinstance(band, Sequence) and not isinstance(band, str) and len(band) == 2
          and all(isinstance(b, Real) and not isinstance(b, bool) for b in band))
    lo = hi = math.nan
    if ok:
        lo, hi = float(band[0]), float(band[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        what = name or f'band_hz={list(band) if isinstance(band, Sequence) else band!r}'
        raise ConfigError(f'{what} must be [lo, hi] [Hz]: two numbers with 0 <= lo < hi')
    return lo, hi


def pipeline_config(vals: Mapping[str, Any]) -> PipelineConfig:
    """
    Build and validate the pipeline configuration from parameter values.

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    if vals['segments'] is None:  # 'segments:=[]': rcl cannot type an empty list
        raise ConfigError('segments=[] must name at least one body segment')
    check_ranges(TRANSMISSIBILITY_PARAMS, vals)
    plot_settings(vals)  # the plotting topics' parameters are refused like the others
    nperseg = int(vals['welch.nperseg'])
    noverlap = int(round(float(vals['welch.overlap']) * nperseg))
    band = check_band(vals['band_hz'])
    return PipelineConfig(
        fs=float(vals['fs_hz']), segments=tuple(vals['segments']),
        input_axes=tuple(vals['input_axes']), output_axes=tuple(vals['output_axes']),
        nperseg=nperseg, noverlap=min(noverlap, nperseg - 1), window=str(vals['welch.window']),
        detrend=str(vals['welch.detrend']),
        averaging=parse_averaging(str(vals['welch.averaging'])),
        n_sliding=int(vals['welch.n_sliding']), tau_segments=float(vals['welch.tau_segments']),
        max_bridge_s=float(vals['align.max_bridge_s']),
        gap_factor=float(vals['align.gap_factor']),
        saturation_mps2=float(vals['align.saturation_mps2']),
        rate_tolerance=float(vals['align.rate_tolerance']),
        max_lag_s=float(vals['align.max_lag_s']), band_hz=(float(band[0]), float(band[1])))


DEFAULT_FLOAT_TOPICS = ['aw_x', 'aw_y', 'aw_z', 'running_rms_x', 'running_rms_y',
                        'running_rms_z', 'vdv_x', 'vdv_y', 'vdv_z', 'vector_sum', 'a8',
                        'seat_aw_z']

COMFORT_PARAMS: tuple[Param, ...] = (
    Param('segments', ['head', 'sternum', 'pelvis'],
          'Body segments; each has an IMU on body_topic with {segment} filled in'),
    Param('predicted', True,
          'Also meter the predicted IMUs on predicted_topic (optional: used when published)'),
    Param('platform_topic', 'platform/imu', 'Platform (excitation) IMU topic',
          read_only=True),
    Param('body_topic', 'body/{segment}/imu', 'Body IMU topic pattern', read_only=True),
    Param('predicted_topic', 'predicted/{segment}/imu', 'Predicted IMU topic pattern',
          read_only=True),
    Param('output_prefix', 'comfort', 'DiagnosticArray topic, prefix of the Float64 topics '
          '<prefix>/<location>/<metric> and of the alarms <prefix>/alarms', read_only=True),
    Param('posture', 'seated', 'ISO 2631-1 preset of every location: seated, standing or '
          'recumbent'),
    Param('location', '', "Preset location within the posture ('' = its default: seat, "
          'floor, pelvis; also backrest, feet, head)'),
    Param('fs_hz', 0.0, 'Sensor rate [Hz]; 0 = measured from the first 64 header-stamp '
          'intervals of each stream', 0.0, 100000.0),
    Param('running.method', 'linear', 'Running r.m.s. / MTVV integration: linear or '
          'exponential'),
    Param('running.tau_s', 1.0, 'Running r.m.s. time constant [s] (ISO: 1 s)', 0.01, 3600.0),
    Param('exposure.daily_duration_s', 0.0, 'Daily exposure time A(8) and the VDV exposure '
          'are projected to [s] (wbv-ros analyze --exposure-hours H is 3600 H); 0 = the '
          'exposure measured so far (every partial exposure of the record)', 0.0, 86400.0),
    Param('exposure.reference_s', 28800.0, 'Reference duration T0 of A(T0) [s]: 8 h per '
          'Directive 2002/44/EC; shorter only for tests and demos', 1.0, 86400.0),
    Param('exposure.persist', True, 'Keep the exposure record across a restart: written to '
          'exposure.state_file, read back on start (opt out: false)', read_only=True),
    Param('exposure.state_file', '', "Exposure record file; '' = $ROS_HOME/wbv_ros/"
          '<node name>_exposure.json (ROS_HOME default ~/.ros)', read_only=True),
    Param('exposure.state_period_s', 5.0, 'Period of writing the exposure record [s]', 0.1,
          3600.0),
    Param('exposure.max_age_s', 57600.0, 'An exposure record last written longer ago is a '
          'previous shift: started afresh [s]', 1.0, 1e7),
    Param('reset_enabled', False, 'Offer the ~/reset service (std_srvs/Trigger) that starts a '
          'new exposure', read_only=True),
    Param('saturation_mps2', 156.9, 'Clipping level (0 = off) [m/s^2]: samples at or beyond '
          'it are dropped and mark an ISO 8041-1 overload on their axis', 0.0, 1e5),
    Param('motion_sickness', True, 'Also compute MSDV_z (Wf; reported after 100 s)'),
    Param('dc_window_s', 1.0, 'Start segment whose mean primes the weighting filters '
          '(gravity) [s]', 0.0, 60.0),
    Param('thresholds.comfort_warn_mps2', 0.8, 'Vector sum from which a location is WARN '
          "(0.8: Annex C 'uncomfortable'); 0 = off [m/s^2]", 0.0, 1000.0),
    Param('thresholds.comfort_error_mps2', 2.0, 'Vector sum from which a location is ERROR '
          "(2.0: 'extremely uncomfortable'); 0 = off [m/s^2]", 0.0, 1000.0),
    Param('publish_period_s', 0.2, 'Period of comfort and the Float64 topics [s]',
          0.01, 3600.0),
    Param('float_topics', list(DEFAULT_FLOAT_TOPICS),
          'Metrics also published as std_msgs/Float64 on <prefix>/<location>/<metric>'),
    Param('transmissibility.enabled', True,
          'Weighted transmissibility of each body location (own aligner + Welch)'),
    Param('transmissibility.fs_hz', 200.0, 'Grid rate of the weighted transmissibility [Hz]',
          10.0, 10000.0),
    Param('transmissibility.nperseg', 1024, 'Welch segment length [samples]', 16, 1 << 20),
    Param('stale_s', 3.0, 'A stream silent for longer than this is WARN (stale) on '
          '/diagnostics and its comfort values are marked stale, not current [s]', 0.01,
          3600.0),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics and comfort/alarms [s]', 0.05,
          3600.0),
    *MOUNTING_PARAMS,
)


def comfort_config(vals: Mapping[str, Any]) -> Any:
    """
    Build and validate the comfort node's configuration from parameter values.

    Returns
    -------
    wbv_ros.core.comfort.ComfortConfig

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    from wbv_ros.core.comfort import ComfortConfig, MeterSettings, NUMERIC_KEYS
    if vals['segments'] is None:  # 'segments: []' in a params file: rcl cannot type it
        vals = dict(vals, segments=[])
    check_ranges(COMFORT_PARAMS, vals)
    segments = tuple(str(s) for s in vals['segments'])
    bad = [s for s in segments if not s or not s.replace('_', '').isalnum()]
    if bad or 'platform' in segments or 'predicted' in segments \
            or len(set(segments)) != len(segments):
        raise ConfigError(f'segments={list(segments)!r}: names must be distinct, '
                          "alphanumeric and not 'platform' or 'predicted'")
    posture = str(vals['posture'])
    location = str(vals['location']) or None
    fs = float(vals['fs_hz'])
    daily = float(vals['exposure.daily_duration_s'])
    try:
        meter = MeterSettings(posture=posture, location=location, fs_hz=fs if fs > 0 else None,
                              running=str(vals['running.method']),  # type: ignore[arg-type]
                              tau_s=float(vals['running.tau_s']),
                              exposure_duration_s=daily if daily > 0 else None,
                              motion_sickness=bool(vals['motion_sickness']),
                              dc_window_s=float(vals['dc_window_s']),
                              saturation_mps2=float(vals['saturation_mps2']))
    except ConfigError as err:
        raise ConfigError(f'posture/location/running.method: {err}') from None
    warn = float(vals['thresholds.comfort_warn_mps2'])
    error = float(vals['thresholds.comfort_error_mps2'])
    if warn > 0 and error > 0 and error < warn:
        raise ConfigError(f'thresholds.comfort_error_mps2={error} is below '
                          f'thresholds.comfort_warn_mps2={warn}')
    floats = tuple(str(k) for k in vals['float_topics'])
    unknown = [k for k in floats if k not in NUMERIC_KEYS]
    if unknown:
        raise ConfigError(f'float_topics: unknown metric(s) {unknown}; known: '
                          f'{", ".join(NUMERIC_KEYS)}')
    tr = None
    if bool(vals['transmissibility.enabled']):
        tfs = float(vals['transmissibility.fs_hz'])
        nperseg = int(vals['transmissibility.nperseg'])
        try:
            tr = PipelineConfig(fs=tfs, segments=('body',), nperseg=nperseg,
                                noverlap=nperseg // 2, band_hz=(0.5, min(20.0, 0.45 * tfs)))
        except ConfigError as err:
            raise ConfigError(f'transmissibility.*: {err}') from None
    return ComfortConfig(meter=meter, segments=segments, predicted=bool(vals['predicted']),
                         exposure_reference_s=float(vals['exposure.reference_s']),
                         comfort_warn_mps2=warn, comfort_error_mps2=error,
                         float_topics=floats, transmissibility=tr,
                         daily_duration_s=daily if daily > 0 else None,
                         persist=bool(vals['exposure.persist']),
                         state_file=str(vals['exposure.state_file']),
                         state_period_s=float(vals['exposure.state_period_s']),
                         max_age_s=float(vals['exposure.max_age_s']),
                         reset_enabled=bool(vals['reset_enabled']))


RIG_PARAMS: tuple[Param, ...] = (
    Param('segments', ['head', 'sternum', 'pelvis'],
          'Body IMUs to simulate (with a model: those of its segments that are listed)'),
    Param('model', '', "Body model: '' or 'rig' = the seated chain, else a catalog name or a "
          'model file path', read_only=True),
    Param('mass_kg', 0.0, 'Subject body mass [kg] (0 = the model default)', 0.0, 500.0,
          read_only=True),
    Param('height_m', 0.0, 'Subject stature [m] (0 = the model default)', 0.0, 3.0,
          read_only=True),
    Param('posture', '', "Seated posture ('' = the model default)", read_only=True),
    Param('set', '', 'Model parameter/option overrides, name=value separated by commas',
          read_only=True),
    Param('seed', 0, 'Random seed of excitation and noise', 0, 2 ** 31 - 1),
    Param('rms_mps2', [0.5, 0.5, 1.0], 'Platform acceleration r.m.s. x, y, z [m/s^2]'),
    Param('step_s', 0.02, 'Publishing period: samples of this much time go out at once [s]',
          0.001, 1.0),
    Param('speed', 1.0, 'Rig time per wall-clock time (stamps run ahead when > 1)', 0.01,
          100.0),
    Param('platform_topic', 'platform/imu', 'Platform IMU topic', read_only=True),
    Param('body_topic', 'body/{segment}/imu', 'Body IMU topic pattern', read_only=True),
)
"""Parameters of the simulated rig node (validated by ``nodes.rig.rig_config_from_params``,
which builds the model)."""

DIAGNOSIS_PARAMS: tuple[Param, ...] = (
    Param('model', 'supine_planar_rigid', 'The model the prediction node runs (catalog name '
          'or model file)', read_only=True),
    Param('mass_kg', 0.0, 'Subject body mass [kg] (0 = the model default)', 0.0, 500.0,
          read_only=True),
    Param('height_m', 0.0, 'Subject stature [m] (0 = the model default)', 0.0, 3.0,
          read_only=True),
    Param('posture', '', "Posture ('' = the model default)", read_only=True),
    Param('input_prefix', 'transmissibility', 'Prefix of the transmissibility topics '
          '(<prefix>/{frequency,h1,coherence,multiple_coherence,summary})', read_only=True),
    Param('output_topic', 'diagnosis', 'DiagnosticArray of the mismatch alerts',
          read_only=True),
    Param('band_hz', [0.5, 20.0], 'Band of the check [Hz]', read_only=True),
    Param('alpha', 0.01, 'Family-wise error rate of the band scan', 1e-9, 0.5,
          read_only=True),
    Param('min_averages', 20.0, 'Averages needed before deciding', 2.0, 1e9, read_only=True),
    Param('min_coherence', 0.3, 'Bins below this coherence are not used', 0.0, 1.0,
          read_only=True),
    Param('nperseg', 512, 'Welch segment length of the transmissibility node [samples] '
          '(the variance of its estimate)', 8, 1 << 20, read_only=True),
    Param('window', 'hann', 'Welch window of the transmissibility node', read_only=True),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics health reports [s]', 0.05,
          3600.0, read_only=True),
)
"""Parameters of the diagnosis node (config/diagnosis.yaml)."""


@dataclass(frozen=True)
class DiagnosisConfig:
    """Validated settings of the diagnosis node (see :data:`DIAGNOSIS_PARAMS`)."""

    model: str
    mass_kg: float
    height_m: float
    posture: str
    input_prefix: str
    output_topic: str
    band_hz: tuple[float, float]
    alpha: float
    min_averages: float
    min_coherence: float
    nperseg: int
    window: str
    diagnostics_period_s: float


def diagnosis_config(vals: Mapping[str, Any]) -> DiagnosisConfig:
    """
    Build and validate the diagnosis node's configuration from parameter values.

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    check_ranges(DIAGNOSIS_PARAMS, vals)
    band = list(vals['band_hz']) if vals['band_hz'] is not None else []
    if len(band) != 2 or not all(isinstance(b, (int, float)) for b in band) \
            or not 0 <= band[0] < band[1]:
        raise ConfigError(f'band_hz={band!r} must be [lo, hi] with 0 <= lo < hi')
    if not str(vals['model']).strip():
        raise ConfigError("model='' must name a catalog model or a model file")
    for key in ('input_prefix', 'output_topic'):
        if not str(vals[key]).strip('/'):
            raise ConfigError(f'{key}={vals[key]!r} must name a topic')
    nperseg = int(vals['nperseg'])
    WelchConfig(fs=1.0, nperseg=nperseg, noverlap=nperseg // 2,
                window=str(vals['window']))  # ConfigError names the window
    return DiagnosisConfig(
        model=str(vals['model']), mass_kg=float(vals['mass_kg']),
        height_m=float(vals['height_m']), posture=str(vals['posture']),
        input_prefix=str(vals['input_prefix']), output_topic=str(vals['output_topic']),
        band_hz=(float(band[0]), float(band[1])), alpha=float(vals['alpha']),
        min_averages=float(vals['min_averages']), min_coherence=float(vals['min_coherence']),
        nperseg=nperseg, window=str(vals['window']),
        diagnostics_period_s=float(vals['diagnostics_period_s']))
