# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Offline analysis of recordings through the same core objects the live nodes run.

Streams are fed to :class:`~wbv_ros.core.pipeline.TransmissibilityPipeline` in stamp order
(chunks of ``chunk_s`` of stamp time, every stream in turn), as a live graph would deliver
them; the aligner makes the result independent of the chunking. Comfort metrics come from one
:class:`~wbv_ros.core.comfort.LocationMeter` per location, as in the comfort node.

Plain accelerometer files (CSV / text) are read by :func:`read_accel_file`: one column name
per column (``platform.x``, ``head.z``, ``t`` for a time column in seconds, ``-`` to skip),
delimiter comma, tab or blanks (detected), an optional header line, ``#`` comments.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from wbv_ros.core.comfort import (
    combine_metrics,
    ComfortMetrics,
    LocationMeter,
    MeterSettings,
    metrics_dict,
    split_exposure,
)
from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.files import json_safe as _finite
from wbv_ros.core.pipeline import AXES, PipelineConfig, summarize, TransmissibilityPipeline
from wbv_ros.core.seat import InputSpectrum, seat_values, weighted_transmissibilities
from wbv_ros.core.spectral import geometric_mean, Transmissibility
from wbv_ros.offline.bag import bag_topics, default_topics, IMU_TYPE, ImuSeries, read_imu_streams

__all__ = ['AccelFile', 'analysis_json', 'analyze_streams', 'auto_fs', 'combine',
           'combine_comfort', 'discover_segments', 'feed', 'FEED_CHUNK_S', 'FEED_MERGE',
           'few_averages', 'is_plain_file', 'MAX_LINE_BYTES', 'MAX_STAMP_S', 'parse_columns',
           'PLAIN_SUFFIXES_NOT', 'read_accel_file', 'read_bag', 'recording_comfort',
           'recording_config', 'RecordingResult', 'SCHEMA', 'segments_from_topics']

SCHEMA = 'wbv_ros.analysis/1'


FEED_CHUNK_S = 1.0
"""Stamp time pushed per stream and call by :func:`feed` [s]. The aligned samples do not
depend on it, but the Welch accumulators sum the segments of one push together, and a few of
the aligner's judgements depend on the pushes (the first push of a stream, the settling of
its rate, a rate change, a buffer overflow): 1 s is the reference."""

FEED_MERGE = 10
"""Consecutive chunks :func:`feed` pushes at once where that gives the 1 s result (per-push
costs dominate 1 s chunks: 10 s take a third of the time)."""


def feed(pipeline: TransmissibilityPipeline, streams: Mapping[str, ImuSeries],
         chunk_s: float = FEED_CHUNK_S, merge: int = FEED_MERGE) -> None:
    """
    Push whole recordings into ``pipeline`` in stamp order, ``chunk_s`` at a time.

    Only the chunks that hold samples are visited: the work is bounded by the number of
    samples, not by the stamp range (a stamp at 0 or 1e8 s ahead among 2023 stamps would
    otherwise mean 1e9 empty chunks).

    Up to ``merge`` consecutive chunks go into one push per stream where the aligner judges
    them as it would chunk by chunk: every stream has samples in each of them, their stamps
    only increase, and the aligner is :meth:`~TransmissibilityPipeline.steady` (rates settled
    and in force). A merged push after which a stream's rate changed or its buffer
    overflowed is undone and fed chunk by chunk. The spectra then differ from chunk-by-chunk
    feeding in the last digits only (the Welch sums group the segments by push; ~1e-16
    relative), every counter and every other output is the same.
    """
    starts = [int(s.t_ns.min()) for s in streams.values() if s.t_ns.size]
    if not starts:
        return
    t0 = min(starts)
    step = max(int(chunk_s * 1e9), 1)
    # Bag order may hold stamps out of order: cut by position in the bag, not by sorting,
    # so the aligner sees the disorder and counts it. Chunk index of each sample (by the
    # running maximum of its stream's stamps, so that the cuts are monotonic).
    chunk = {name: (np.maximum.accumulate(s.t_ns) - t0) // step
             for name, s in streams.items() if s.t_ns.size}
    occupied = np.unique(np.concatenate([np.unique(c) for c in chunk.values()]))
    cuts = {name: np.searchsorted(c, np.append(occupied, occupied[-1] + 1), side='left')
            for name, c in chunk.items()}

    def push(k0: int, k1: int) -> None:  # chunks k0..k1-1, every stream in turn
        for name in chunk:
            a, b = cuts[name][k0], cuts[name][k1]
            if b > a:
                s = streams[name]
                pipeline.push(name, s.t_ns[a:b], s.acc[a:b])

    # A stream pushed a merged chunk ahead of the others must stay well within max_lag_s.
    merge = max(1, min(int(merge), int(pipeline.config.max_lag_s / 3.0 / chunk_s)))
    if merge > 1 and set(chunk) == set(pipeline.config.streams):
        # Chunks every stream has samples in, one chunk after the previous one; samples
        # whose stamp is not after every earlier stamp of their stream (prefix counts).
        present = np.all([np.diff(c) > 0 for c in cuts.values()], axis=0)
        follows = present.copy()
        follows[1:] &= np.diff(occupied) == 1
        disorder = {}
        for name, s in streams.items():
            late = np.zeros(s.t_ns.size + 1, np.int64)
            late[2:] = np.cumsum(s.t_ns[1:] <= np.maximum.accumulate(s.t_ns)[:-1])
            disorder[name] = late
    else:
        merge = 1
    k = 0
    while k < occupied.size:
        m = 1
        if merge > 1 and present[k]:
            while m < merge and k + m < occupied.size and follows[k + m]:
                m += 1
            while m > 1 and any(disorder[n][cuts[n][k + m]] != disorder[n][cuts[n][k]]
                                for n in chunk):
                m -= 1
        if m > 1 and pipeline.steady():
            saved = _snapshot(pipeline)
            if saved is not None:
                before = _judged(pipeline)
                push(k, k + m)
                if _judged(pipeline) == before:
                    k += m
                    continue
                _restore(saved)
        push(k, k + 1)
        k += 1


def _judged(pipeline: TransmissibilityPipeline) -> list[tuple[int, int]]:
    """List the counters a merged push must leave as they were: rate changes, overflow."""
    return [(c['rate_changes'], c['overflow']) for c in pipeline.health()['streams'].values()]


def _snapshot(pipeline: TransmissibilityPipeline) -> list[tuple[Any, dict[str, Any]]] | None:
    """
    Copy the state of ``pipeline`` and of its block listeners' objects (an InputSpectrum).

    What :func:`_restore` puts back; None if one of them is not a plain object (then nothing
    is merged).
    """
    owners = [pipeline, *(getattr(f, '__self__', None) for f in pipeline.block_listeners)]
    if not all(o is not None and hasattr(o, '__dict__') for o in owners):
        return None
    memo: dict[int, Any] = {id(o): o for o in owners}  # references among them stay as they are
    memo[id(pipeline.block_listeners)] = pipeline.block_listeners
    states = copy.deepcopy([o.__dict__ for o in owners], memo)
    return list(zip(owners, states))


def _restore(saved: list[tuple[Any, dict[str, Any]]]) -> None:
    for owner, state in saved:
        owner.__dict__.clear()
        owner.__dict__.update(state)


def discover_segments(path: Path, overrides: Mapping[str, str], namespace: str = '/wbv'
                      ) -> tuple[list[str], dict[str, str]]:
    """
    Decide which body segments a bag holds.

    Segments come from ``overrides`` (role → topic from ``--topic``) when any body role is
    given there, else from the bag's ``/wbv/body/<segment>/imu`` topics.
    """
    return segments_from_topics(path, bag_topics(path), overrides, namespace)


def segments_from_topics(path: Path, topics: Mapping[str, str], overrides: Mapping[str, str],
                         namespace: str = '/wbv') -> tuple[list[str], dict[str, str]]:
    """
    :func:`discover_segments` from a bag's topic → message type (already read).

    A recording with one IMU is metered alone (comfort and exposure, no transmissibility):
    only a platform (no body topic), or only body segments (the default platform topic is
    not in the bag and not mapped).

    Returns
    -------
    (list of str, dict)
        Body segments and role → topic.

    Raises
    ------
    BagError
        No IMU topic of the layout and none mapped (the message lists the Imu topics).
    """
    roles = dict(overrides)
    body = [r for r in roles if r != 'platform']
    if not body:
        prefix = f'{namespace}/body/'
        body = sorted(t[len(prefix):-len('/imu')] for t, ty in topics.items()
                      if t.startswith(prefix) and t.endswith('/imu') and ty == IMU_TYPE)
    full = default_topics(body, namespace)
    full.update(roles)
    if 'platform' not in roles and full['platform'] not in topics and body:
        del full['platform']  # body IMUs only: each is metered alone
    if not body and full['platform'] not in topics:
        imus = sorted(t for t, ty in topics.items() if ty == IMU_TYPE)
        # Recorded under another namespace (a graph started with -r __ns:=/rig2)?
        others = sorted({t[:t.index('/body/')] or '/' for t in imus if '/body/' in t}
                        | {t[:-len('/platform/imu')] or '/' for t in imus
                           if t.endswith('/platform/imu')})
        hint = f'--namespace {others[0]}' if others else \
            '--topic platform=/topic or --topic head=/topic'
        raise BagError(f'{path}: no IMU topic of the layout ({namespace}/platform/imu, '
                       f'{namespace}/body/<segment>/imu); Imu topics there: '
                       f'{", ".join(imus) or "none"} (try {hint})')
    return body, full


def read_bag(path: Path, overrides: Mapping[str, str], namespace: str = '/wbv'
             ) -> tuple[list[str], dict[str, ImuSeries]]:
    """
    Discover the segments of a bag and read its streams, opening it once.

    Parameters
    ----------
    path : Path
        Bag.
    overrides : mapping
        Role → topic from ``--topic``.
    namespace : str
        Topic namespace of the default layout.

    Returns
    -------
    (list of str, dict)
        Body segments and role → :class:`~wbv_ros.offline.bag.ImuSeries`.
    """
    found: list[list[str]] = []

    def choose(topics: dict[str, str]) -> dict[str, str]:
        body, full = segments_from_topics(path, topics, overrides, namespace)
        found.append(body)
        return full

    streams = read_imu_streams(path, choose)
    return found[0], streams


def auto_fs(streams: Mapping[str, ImuSeries]) -> float:
    """
    Grid rate for ``--fs auto``: the slowest stream's median rate, to whole Hz.

    Raises
    ------
    BagError
        A stream too short, or whose stamps never increase (all equal, e.g. all zero).
    """
    rates = []
    for name, s in streams.items():
        if s.t_ns.size < 3:
            raise BagError(f'stream {name} has {s.t_ns.size} samples: too short to analyse')
        dt = np.diff(np.sort(s.t_ns))
        dt = dt[dt > 0]
        if dt.size < 2:
            raise BagError(f'stream {name}: its {s.t_ns.size} stamps hold {dt.size + 1} '
                           f'distinct value(s) (all {int(s.t_ns[0])} ns?): no sample rate; '
                           'the driver does not fill header.stamp')
        rates.append(1e9 / float(np.median(dt)))
    return float(round(min(rates)))


def recording_config(vals: Mapping[str, Any], segments: Sequence[str],
                     streams: Mapping[str, ImuSeries]) -> PipelineConfig:
    """
    Validate the pipeline settings of one recording from parameter values.

    ``fs_hz: 'auto'`` becomes the slowest stream's rate (:func:`auto_fs` over the platform and
    the segments) and the band's upper edge is clipped to 0.45 of it.
    """
    from wbv_ros.core.params import check_band, pipeline_config
    v = dict(vals, segments=list(segments))
    check_band(v['band_hz'])
    if v['fs_hz'] == 'auto':
        v['fs_hz'] = auto_fs({k: streams[k] for k in ('platform', *segments)})
        v['band_hz'] = [float(v['band_hz'][0]), min(float(v['band_hz'][1]), 0.45 * v['fs_hz'])]
    return pipeline_config(v)


PLAIN_SUFFIXES_NOT = ('.bag', '.db3', '.mcap', '.yaml', '.yml')


def is_plain_file(path: Path) -> bool:
    """Tell whether ``path`` is a plain accelerometer file (a regular file, not a bag)."""
    path = Path(path)
    return path.is_file() and path.suffix.lower() not in PLAIN_SUFFIXES_NOT


def parse_columns(spec: str | Sequence[str]) -> list[str]:
    """
    Check a column map: ``location.axis``, ``t`` (time [s]) or ``-`` (skip), one per column.

    Raises
    ------
    ConfigError
        Naming the bad entry.
    """
    names = [c.strip() for c in (spec.split(',') if isinstance(spec, str) else spec)]
    seen = set()
    for name in names:
        if name in ('-', ''):
            if name == '':
                raise ConfigError(f'--columns {",".join(names)!r}: empty column name (use - '
                                  'to skip a column)')
            continue
        if name == 't':
            pass
        else:
            loc, dot, axis = name.rpartition('.')
            if not dot or axis not in AXES or not loc or not loc.replace('_', '').isalnum():
                raise ConfigError(f'--columns: {name!r} is not location.axis (e.g. '
                                  "platform.z), 't' or '-'")
        if name in seen:
            raise ConfigError(f'--columns: {name!r} appears twice')
        seen.add(name)
    if not any(n not in ('-', 't') for n in names):
        raise ConfigError('--columns names no acceleration column (e.g. platform.z)')
    return names


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class AccelFile:
    """A plain accelerometer file read into streams."""

    streams: dict[str, ImuSeries]
    axes: dict[str, tuple[str, ...]]
    columns: list[str]
    delimiter: str
    header: bool
    time_column: bool


MAX_LINE_BYTES = 1 << 16
"""Longest line of a plain accelerometer file [bytes] (a line holds a few numbers)."""
MAX_STAMP_S = 9.2e9
"""Largest time [s] an int64 nanosecond stamp holds (2**63 ns = 9.22e9 s, year 2262)."""
_PARSE_ROWS = 1 << 16  # lines converted to numbers at a time (bounded temporary lists)


def _text_lines(path: Path):  # type: ignore[no-untyped-def]
    """
    (line number, text without comment) of the non-empty lines of a text file, streamed.

    Raises
    ------
    BagError
        Unreadable, a NUL byte (binary data, a sparse or truncated file) or a line longer
        than :data:`MAX_LINE_BYTES` -- found on the way, before the file is read whole.
    """
    try:
        fh = open(path, 'rb')
    except OSError as err:
        raise BagError(f'cannot read {path}: {err.strerror or err}') from None
    with fh:
        k = 0
        while True:
            try:
                raw = fh.readline(MAX_LINE_BYTES + 1)
            except OSError as err:
                raise BagError(f'cannot read {path}: {err.strerror or err}') from None
            if not raw:
                return
            k += 1
            if b'\0' in raw:
                raise BagError(f'{path}: line {k}: NUL byte (binary data, not a text '
                               'accelerometer file)')
            if len(raw) > MAX_LINE_BYTES and not raw.endswith(b'\n'):
                raise BagError(f'{path}: line {k} is longer than {MAX_LINE_BYTES // 1024} kB: '
                               'not a text accelerometer file')
            line = raw.decode('utf-8', errors='replace').split('#', 1)[0].strip()
            if line:
                yield k, line


def _time_stamps(path: Path, t: np.ndarray, line_of: np.ndarray) -> np.ndarray:
    """
    Stamps [ns] of a time column in seconds: finite, within int64, strictly increasing at 1 ns.

    Raises
    ------
    BagError
        Naming the line: non-increasing times, times beyond int64 nanoseconds (epoch
        nanoseconds written as seconds), or steps finer than the 1 ns stamp resolution.
    """
    dt = np.diff(t)
    if np.any(dt <= 0):
        r = int(np.nonzero(dt <= 0)[0][0]) + 1
        raise BagError(f'{path}: line {line_of[r]}: time column not increasing '
                       f'({t[r - 1]!r} then {t[r]!r})')
    big = np.abs(t) > MAX_STAMP_S
    if np.any(big):
        r = int(np.nonzero(big)[0][0])
        hint = ' (nanoseconds? divide by 1e9)' if abs(t[r]) > 1e15 else ''
        raise BagError(f'{path}: line {line_of[r]}: time {t[r]:.6g} is beyond int64 '
                       f'nanosecond stamps: the t column is in seconds{hint}')
    t_ns = np.round(t * 1e9).astype(np.int64)
    same = np.diff(t_ns) <= 0
    if np.any(same):
        r = int(np.nonzero(same)[0][0]) + 1
        raise BagError(f'{path}: line {line_of[r]}: time step {t[r] - t[r - 1]:.3g} s is '
                       'finer than the 1 ns stamp resolution (the t column is in seconds)')
    return t_ns


def read_accel_file(path: Path, columns: str | Sequence[str] | None,
                    fs: float | None) -> AccelFile:
    """
    Read a plain accelerometer file (CSV or text) into one stream per location.

    The file is streamed line by line (memory bounded by its numbers, not by its size; a
    binary or sparse file is refused at its first NUL byte).

    Parameters
    ----------
    path : Path
        The file.
    columns : str or sequence of str, optional
        Column map (:func:`parse_columns`); None takes it from a header line that holds
        such names.
    fs : float, optional
        Sample rate [Hz] when there is no ``t`` column (stamps ``i / fs``), in
        (0, 1e9] Hz (stamps are whole nanoseconds).

    Returns
    -------
    AccelFile
        Streams (missing axes of a location are zero and left out of ``axes``).

    Raises
    ------
    BagError
        The file cannot be read or does not match the column map.
    ConfigError
        Bad column map or rate.
    """
    path = Path(path)
    if fs is not None and not (math.isfinite(fs) and 0.0 < fs <= 1e9):
        raise ConfigError(f'--fs {fs!r} must be a sample rate in (0, 1e9] Hz (stamps are '
                          'whole nanoseconds)')
    lines = _text_lines(path)
    first_item = next(lines, None)
    if first_item is None:
        raise BagError(f'{path}: no data lines')
    first = first_item[1]
    delim = ',' if ',' in first else ('\t' if '\t' in first else ' ')

    def split(line: str) -> list[str]:
        return [x.strip() for x in line.split(delim)] if delim != ' ' else line.split()

    header = not all(_is_number(x) for x in split(first))
    if header:
        head_names = split(first)
        if columns is None:
            try:
                columns = parse_columns(head_names)
            except ConfigError:
                raise ConfigError(f'{path}: header {" ".join(head_names)!r} does not name '
                                  'the columns: give --columns (e.g. platform.x,platform.y,'
                                  'platform.z)') from None
    if columns is None:
        raise ConfigError(f'{path}: no header naming the columns: give --columns (e.g. '
                          't,platform.x,platform.y,platform.z)')
    names = parse_columns(columns)
    if 't' not in names and fs is None:
        raise ConfigError(f'{path}: no time column (t): give the sample rate with --fs')
    blocks: list[np.ndarray] = []
    numbers: list[int] = []
    rows: list[list[float]] = []

    def flush() -> None:
        if rows:
            blocks.append(np.array(rows, dtype=np.float64))
            rows.clear()
    body = lines if header else _chain_first(first_item, lines)
    for k, ln in body:
        tokens = split(ln)
        if len(tokens) != len(names):
            raise BagError(f'{path}: line {k} has {len(tokens)} columns, --columns names '
                           f'{len(names)}')
        try:
            rows.append([float(x) for x in tokens])
        except ValueError:
            bad = next(x for x in tokens if not _is_number(x))
            raise BagError(f'{path}: line {k}: {bad!r} is not a number') from None
        numbers.append(k)
        if len(rows) >= _PARSE_ROWS:
            flush()
    flush()
    if not blocks:
        raise BagError(f'{path}: header only, no samples')
    data = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
    line_of = np.asarray(numbers, dtype=np.int64)
    used = [i for i, n in enumerate(names) if n != '-']
    if not np.all(np.isfinite(data[:, used])):
        r = int(np.nonzero(~np.all(np.isfinite(data[:, used]), axis=1))[0][0])
        raise BagError(f'{path}: line {line_of[r]}: non-finite value')
    if data.shape[0] < 2:
        raise BagError(f'{path}: {data.shape[0]} sample: too short')
    if 't' in names:
        t_ns = _time_stamps(path, data[:, names.index('t')], line_of)
    else:
        assert fs is not None
        if data.shape[0] / fs > MAX_STAMP_S:
            raise ConfigError(f'--fs {fs!r}: {data.shape[0]} samples would last '
                              f'{data.shape[0] / fs:.3g} s, beyond int64 nanosecond stamps')
        t_ns = np.round(np.arange(data.shape[0]) * (1e9 / fs)).astype(np.int64)
    locations = list(dict.fromkeys(n.rpartition('.')[0] for n in names if n not in ('-', 't')))
    streams, axes = {}, {}
    for loc in locations:
        acc = np.zeros((data.shape[0], 3))
        present = []
        for j, a in enumerate(AXES):
            if f'{loc}.{a}' in names:
                acc[:, j] = data[:, names.index(f'{loc}.{a}')]
                present.append(a)
        streams[loc] = ImuSeries(t_ns, acc, path.stem)
        axes[loc] = tuple(present)
    return AccelFile(streams, axes, names, {',': 'comma', '\t': 'tab', ' ': 'blank'}[delim],
                     header, 't' in names)


def _chain_first(first: tuple[int, str], rest: Any) -> Any:
    """``first`` then the items of ``rest``."""
    yield first
    yield from rest


@dataclass
class RecordingResult:
    """Analysis of one recording (``pipeline`` and ``transmissibility`` None without body)."""

    path: str
    pipeline: TransmissibilityPipeline | None
    transmissibility: Transmissibility | None
    streams: dict[str, ImuSeries] = field(default_factory=dict)
    meters: dict[str, LocationMeter] = field(default_factory=dict)
    axes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    input_gxx: np.ndarray | None = None


def analyze_streams(path: str, streams: Mapping[str, ImuSeries],
                    config: PipelineConfig | None, chunk_s: float = FEED_CHUNK_S,
                    settings: MeterSettings | None = None,
                    axes: Mapping[str, Sequence[str]] | None = None,
                    comfort: bool = True) -> RecordingResult:
    """
    Run the transmissibility pipeline (when ``config`` is given) and the comfort meters.

    Parameters
    ----------
    path : str
        Name of the recording (for messages and the JSON).
    streams : mapping
        Location -> samples; 'platform' is the input.
    config : PipelineConfig or None
        Pipeline settings; None: comfort only.
    chunk_s : float
        Feeding chunk [s].
    settings : MeterSettings, optional
        Comfort meter settings (default seated).
    axes : mapping, optional
        Axes really measured per location (default all three).
    comfort : bool
        Run the comfort meters (identification and diagnosis need only the spectra).
    """
    settings = settings if settings is not None else MeterSettings()
    if config is not None:  # one clipping level for the aligner and the meters
        settings = dataclasses.replace(settings, saturation_mps2=config.saturation_mps2)
    meters = {}
    for name, s in streams.items() if comfort else ():
        meter = LocationMeter(name, settings)
        meter.push(s.t_ns, s.acc)
        meters[name] = meter
    result = RecordingResult(path, None, None, dict(streams), meters,
                             {k: tuple(axes.get(k, AXES)) if axes else AXES
                              for k in streams})
    if config is None:
        return result
    pipeline = TransmissibilityPipeline(config)
    spectrum = InputSpectrum(pipeline)
    feed(pipeline, streams, chunk_s)
    spectrum.sync()
    if not pipeline.ready:
        raise BagError(f'{path}: not one Welch segment of {config.nperseg} aligned samples '
                       f'({pipeline.samples} aligned); record longer or lower --nperseg')
    result.pipeline = pipeline
    result.transmissibility = pipeline.estimate()
    result.input_gxx = spectrum.gxx() if spectrum.ready else None
    return result


def combine(results: Sequence[RecordingResult], notes: list[str] | None = None
            ) -> Transmissibility | None:
    """
    One transmissibility over recordings: the geometric mean (thesis Eq. 2.3).

    Recordings with different body channels (a head recording and a trunk one) are combined
    over the output channels they all share; the others are left out and said so in
    ``notes``.

    Raises
    ------
    ConfigError
        Some recordings without body streams, different frequency grids or inputs, or no
        output channel in common (one line).
    """
    with_tr = [r for r in results if r.transmissibility is not None]
    if not with_tr:
        return None
    if len(with_tr) != len(results):
        raise ConfigError('some recordings have body streams and some do not: analyse them '
                          'separately')
    if len(results) == 1:
        return results[0].transmissibility
    trs = [r.transmissibility for r in results if r.transmissibility is not None]
    f0 = trs[0].f
    if any(t.f.shape != f0.shape or not np.allclose(t.f, f0) for t in trs):
        raise ConfigError('recordings give different frequency grids: use one --fs for all')
    if any(t.input_labels != trs[0].input_labels for t in trs):
        raise ConfigError('recordings have different inputs: analyse them separately')
    common = [o for o in trs[0].output_labels if all(o in t.output_labels for t in trs)]
    if not common:
        have = '; '.join(f'{Path(r.path).name}: {_locations(r.transmissibility)}'
                         for r in results)
        raise ConfigError(f'the recordings have no body channel in common ({have}): analyse '
                          'them separately')
    left = sorted({o for t in trs for o in t.output_labels} - set(common))
    if left and notes is not None:
        notes.append(f'combined the body channels all {len(trs)} recordings share '
                     f'({", ".join(common)}); left out: {", ".join(left)}')
    pick = [[t.output_labels.index(o) for o in common] for t in trs]

    def stack(name: str) -> np.ndarray:
        return np.stack([getattr(t, name)[:, k] for t, k in zip(trs, pick)])
    h1 = geometric_mean(stack('h1').transpose(0, 2, 3, 1)).transpose(2, 0, 1)
    h2 = geometric_mean(stack('h2').transpose(0, 2, 3, 1)).transpose(2, 0, 1)
    return Transmissibility(
        f=f0, h1=h1, h2=h2, coherence=np.mean(stack('coherence'), axis=0),
        multiple_coherence=np.mean(stack('multiple_coherence'), axis=0),
        n_averages=float(sum(t.n_averages for t in trs)),
        input_labels=trs[0].input_labels, output_labels=tuple(common),
        extra={'combined': 'geometric_mean', 'records': len(trs)})


def _locations(tr: Transmissibility | None) -> str:
    """Name the body locations of an estimate's outputs ('head', 'sternum, pelvis')."""
    labels = tr.output_labels if tr is not None else ()
    return ', '.join(dict.fromkeys(o.rpartition('.')[0] for o in labels)) or 'none'


def few_averages(results: Sequence[RecordingResult]) -> list[str]:
    """
    One line per recording whose estimate has fewer averages than inputs.

    The multi-input H1 solves the inputs' cross-spectral matrix, singular with fewer
    segments than inputs: |H1| and the peaks are then not estimated (None in the JSON),
    and the user must be told so instead of reading NaN.
    """
    out = []
    for r in results:
        tr = r.transmissibility
        if tr is None or tr.n_averages >= len(tr.input_labels):
            continue
        n, p = tr.n_averages, len(tr.input_labels)
        out.append(f'{r.path}: {n:.0f} averages for {p} inputs: the {p}-input H1 needs at '
                   f'least {p} Welch segments, so |H1| and its peaks are not estimated '
                   '(record longer, lower --nperseg or use fewer --inputs)')
    return out


def _floats(a: np.ndarray) -> list[float | None]:
    arr = np.asarray(a, dtype=float)
    if np.all(np.isfinite(arr)):
        return arr.tolist()  # type: ignore[no-any-return]
    return [_finite(v) for v in arr.tolist()]


def recording_comfort(r: RecordingResult, exposure_s: float | None = None) -> dict[str, Any]:
    """
    Build the comfort block of one recording: metrics per location, SEAT and T_w per body location.

    Parameters
    ----------
    r : RecordingResult
        Analysed recording.
    exposure_s : float, optional
        Daily exposure time this recording stands for [s] (default its measured duration).

    Returns
    -------
    dict
        location -> :func:`~wbv_ros.core.comfort.metrics_dict` plus, for body locations,
        ``seat`` ``{"aw": {x, y, z}, "vdv": {...}, "weightings_match": bool}`` and
        ``weighted_transmissibility`` ``{x, y, z}``; ``samples``, ``gaps``,
        ``overload_samples``, ``screened`` (samples the shared screen dropped, by reason)
        and ``rate_changes`` (revisions of the tracked rate) counters.
    """
    metrics = {name: meter.metrics() for name, meter in r.meters.items()}
    if exposure_s is not None:
        metrics = {k: (combine_metrics([m], [exposure_s]) if m is not None else None)
                   for k, m in metrics.items()}
    tw: dict[str, float] = {}
    plat_m = metrics.get('platform')
    if r.transmissibility is not None and r.input_gxx is not None and plat_m is not None:
        tw = weighted_transmissibilities(r.transmissibility, r.input_gxx,
                                         dict(zip(AXES, plat_m.preset.weightings)))
    return _comfort_dicts(metrics, r.meters, {k: r.axes.get(k, AXES) for k in r.meters},
                          {k: {a: _finite(tw.get(f'{k}.{a}')) for a in AXES}
                           for k in r.meters if k != 'platform'}
                          if r.transmissibility is not None else {}, [r.meters])


def _comfort_dicts(metrics: Mapping[str, ComfortMetrics | None],
                   meters: Mapping[str, LocationMeter], axes: Mapping[str, Sequence[str]],
                   weighted: Mapping[str, Mapping[str, float | None]],
                   all_meters: Sequence[Mapping[str, LocationMeter]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    plat_m = metrics.get('platform')
    for name, m in metrics.items():
        meter = meters[name]
        ax = axes.get(name, AXES)
        d = metrics_dict(m, reason=meter.refused or meter.status(),
                         posture=meter.settings.posture, axes=ax)
        mine = [ms[name] for ms in all_meters if name in ms]
        d['samples'] = sum(x.counters.accepted for x in mine)
        d['gaps'] = sum(x.counters.gaps for x in mine)
        # what the shared sample screen dropped, and how often the time base was revised
        d['screened'] = {k: sum(int(getattr(x.counters, k)) for x in mine)
                         for k in ('saturated', 'non_finite', 'duplicates', 'out_of_order')}
        d['rate_changes'] = sum(x.counters.rate_changes for x in mine)
        d['overload_samples'] = {a: int(sum(int(x.overload_samples[i]) for x in mine))
                                 for i, a in enumerate(AXES)}
        if name != 'platform' and m is not None and plat_m is not None:
            sv = seat_values(m, plat_m)
            d['seat'] = {'aw': {a: _finite(v) if a in ax else None
                                for a, v in zip(AXES, sv.aw)},
                         'vdv': {a: _finite(v) if a in ax else None
                                 for a, v in zip(AXES, sv.vdv)},
                         'weightings_match': sv.weightings_match}
        if name in weighted:
            d['weighted_transmissibility'] = dict(weighted[name])
        out[name] = d
    return out


def _share(exposure_s: float, duration_s: float, recording_s: float) -> float:
    """Compute a location's share of its recording's exposure time (all when it ran throughout)."""
    return exposure_s if duration_s == recording_s else exposure_s * duration_s / recording_s


def combine_comfort(results: Sequence[RecordingResult],
                    exposure_s: float | Sequence[float] | None = None) -> dict[str, Any]:
    """
    Comfort and daily exposure over several recordings of one day (ISO 2631-1, 2002/44/EC).

    Per location, the recordings are partial exposures (:func:`~wbv_ros.core.comfort.
    combine_metrics`): a_w energy-equivalent ``sqrt(sum(a_i**2 t_i) / sum(t_i))``, VDV
    ``(sum VDV_i**4)**0.25``, MTVV and peak the maximum, overload of any recording marks
    the whole; ``A(8) = sqrt(sum(a_i**2 T_i) / 8 h)`` and the VDV exposure ``(sum(VDV_i**4
    T_i / t_i))**0.25`` per axis, worst axis reported. ``T_i``: see
    :func:`~wbv_ros.core.comfort.split_exposure` (None: each recording's duration; one
    number: the total, shared in proportion to the durations; one per recording). SEAT
    from the combined body and platform values; weighted transmissibility the
    duration-weighted mean.

    Parameters
    ----------
    results : sequence of RecordingResult
        Analysed recordings.
    exposure_s : float, sequence of float or None
        Exposure times [s].

    Returns
    -------
    dict
        location -> comfort entry (as :func:`recording_comfort`) with ``recordings`` and
        ``combined: "energy_equivalent"`` when there are several.
    """
    per_rec = [{name: meter.metrics() for name, meter in r.meters.items()} for r in results]
    durations = [max((m.duration_s for m in ms.values() if m is not None), default=0.0)
                 for ms in per_rec]
    e = split_exposure(durations, exposure_s)
    blocks = [recording_comfort(r) for r in results] if len(results) > 1 else []
    metrics: dict[str, ComfortMetrics | None] = {}
    meters: dict[str, LocationMeter] = {}
    axes: dict[str, Sequence[str]] = {}
    for loc in dict.fromkeys(k for r in results for k in r.meters):
        idx = [i for i, ms in enumerate(per_rec) if ms.get(loc) is not None]
        meters[loc] = next(r.meters[loc] for r in results if loc in r.meters)
        axes[loc] = next(r.axes.get(loc, AXES) for r in results if loc in r.meters)
        # each recording's T_i scaled to this location's share of that recording
        metrics[loc] = combine_metrics(
            [per_rec[i][loc] for i in idx],  # type: ignore[misc]
            [_share(e[i], per_rec[i][loc].duration_s, durations[i])  # type: ignore[union-attr]
             for i in idx]) if idx else None
    weighted: dict[str, dict[str, float | None]] = {}
    if results and all(r.transmissibility is not None for r in results):
        single = [recording_comfort(r) for r in results] if not blocks else blocks
        for loc in metrics:
            subs = [b[loc] for b in single if 'weighted_transmissibility' in b.get(loc, {})]
            if subs and len(subs) == len(single):
                w = np.array([float(b.get('duration_s') or 0.0) for b in subs])
                weighted[loc] = _weighted_mean([b['weighted_transmissibility'] for b in subs],
                                               w if w.sum() > 0 else np.ones(len(subs)))
    out = _comfort_dicts(metrics, meters, axes, weighted, [r.meters for r in results])
    if len(results) > 1:
        for loc, d in out.items():
            d['combined'] = 'energy_equivalent'
            d['recordings'] = sum(1 for ms in per_rec if ms.get(loc) is not None)
    return out


def _weighted_mean(dicts: Sequence[Mapping[str, float | None]], w: np.ndarray
                   ) -> dict[str, float | None]:
    res = {}
    for a in AXES:
        vals = [d.get(a) for d in dicts]
        res[a] = None if any(v is None for v in vals) else \
            _finite(float(np.sum(np.array(vals, float) * w) / np.sum(w)))
    return res


def analysis_json(results: Sequence[RecordingResult], tr: Transmissibility | None,
                  config: PipelineConfig | None, comfort: Mapping[str, Any] | None = None,
                  welch: Mapping[str, Any] | None = None,
                  exposure_s: float | Sequence[float] | None = None) -> dict[str, Any]:
    """
    Build the ``wbv_ros.analysis/1`` document (DESIGN.md) for recordings and their estimate.

    ``comfort`` defaults to the comfort of the recordings (:func:`recording_comfort`,
    combined with :func:`combine_comfort`); ``comfort_by_recording`` holds each recording's
    when there are several; ``exposure_s`` are the daily exposure times
    (:func:`combine_comfort`). Without a transmissibility (``tr`` None: no body stream),
    ``channels`` is empty and ``welch`` (fs, nperseg, ... with ``n_averages`` 0) is taken
    from ``welch``.
    """
    channels = []
    if tr is not None and config is not None:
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
    if config is not None and tr is not None:
        welch_doc = {'fs_hz': config.fs, 'nperseg': config.nperseg,
                     'noverlap': config.noverlap, 'window': config.window,
                     'detrend': config.detrend, 'averaging': config.averaging.value,
                     'n_averages': tr.n_averages}
    else:
        welch_doc = dict(welch or {})
        welch_doc['n_averages'] = 0
    doc: dict[str, Any] = {
        'schema': SCHEMA,
        'recordings': [r.path for r in results],
        'welch': welch_doc,
        'combined': 'geometric_mean' if len(results) > 1 else 'none',
        'channels': channels,
        'health': {r.path: (r.pipeline.health() if r.pipeline is not None else
                            {'streams': {n: m.counters.as_dict() for n, m in r.meters.items()}})
                   for r in results},
        'config': config.as_dict() if config is not None else None,
    }
    if comfort is None:
        comfort = combine_comfort(results, exposure_s) if results else {}
    doc['comfort'] = dict(comfort)
    if len(results) > 1:
        durations = [max((cm.duration_s for cm in (m.metrics() for m in r.meters.values())
                          if cm is not None), default=0.0) for r in results]
        e = split_exposure(durations, exposure_s)
        doc['comfort_by_recording'] = {r.path: recording_comfort(r, ei if ei > 0 else None)
                                       for r, ei in zip(results, e)}
    return doc
