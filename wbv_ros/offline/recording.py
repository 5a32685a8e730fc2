# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Where the samples of a recording enter the offline tools: read, check gravity, rotate.

``analyze``, ``identify`` and ``diagnose`` read every bag or plain accelerometer file through
:func:`read_recording`: the streams it returns are in the ISO basicentric axes (each sensor's
mounting applied, when one is configured), so every consumer after it - transmissibility,
comfort meters, the fits - sees the same samples. Each sensor's gravity estimate
(:func:`wbv_ros.core.mounting.gravity_estimate`, over the rest window or the whole recording)
is returned with it, for the JSON (``sensors``) and the warnings.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from wbv_ros.core.align import SATURATION_MPS2, screen_samples
from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.mounting import (
    describe,
    gravity_estimate,
    level_mounting,
    Mounting,
    parse_mountings,
    parse_window,
)
from wbv_ros.offline.bag import ImuSeries

__all__ = ['add_columns_option', 'add_mounting_options', 'as_source', 'body_recording',
           'mounting_note', 'mounting_options', 'MountingOptions', 'parse_float', 'plain_file_fs',
           'read_recording', 'Recording', 'recording_source', 'RecordingSource']


@dataclass(frozen=True)
class MountingOptions:
    """
    How the sensors of a recording are brought into the ISO axes (picklable: worker input).

    Attributes
    ----------
    mountings : dict
        Location → :class:`~wbv_ros.core.mounting.Mounting` (``--mounting``).
    level_window_s : (float, float) or None
        Rest window [s from the first sample] to level every sensor from (``--level-from-rest``);
        also the window of the gravity estimate. None: no levelling, estimate over everything.
    keep_level_mps2 : float
        Samples clipped at this level in the sensor frame pass unrotated (the screen drops
        them as clipped) [m/s²].
    """

    mountings: dict[str, Mounting] = field(default_factory=dict)
    level_window_s: tuple[float, float] | None = None
    keep_level_mps2: float = 0.0


@dataclass
class Recording:
    """One recording read, in ISO axes."""

    path: str
    segments: list[str]
    streams: dict[str, ImuSeries]
    axes: dict[str, tuple[str, ...]]
    sensors: dict[str, dict[str, Any]]
    warnings: list[str]

    @property
    def with_body(self) -> bool:
        """True when there is a platform and at least one body stream (transmissibility)."""
        return bool(self.segments) and 'platform' in self.streams


def add_mounting_options(p: argparse.ArgumentParser) -> None:
    """``--mounting`` and ``--level-from-rest`` (analyze, identify, diagnose)."""
    p.add_argument('--mounting', action='append', default=[], metavar='LOC=R,P,Y',
                   help='orientation of a sensor in the ISO 2631-1 axes: roll,pitch,yaw in '
                        'degrees (static_transform_publisher order, fixed axes x-y-z) or '
                        'LOC=quat:x,y,z,w; rotates that IMU into the ISO axes before any '
                        'metric; repeatable (also the mounting parameter of a --params-file)')
    p.add_argument('--level-from-rest', metavar='START,END',
                   help='rotate every sensor so that its mean acceleration over this rest '
                        'window (seconds from its first sample; N = 0,N) lies on +z '
                        '(roll and pitch; yaw is not observable from gravity)')


def mounting_options(args: argparse.Namespace, vals: Mapping[str, Any] | None = None
                     ) -> MountingOptions:
    """
    Build validated :class:`MountingOptions` from the command line (and a params file's values).

    The ``mounting`` parameter of a ``--params-file`` comes first; ``--mounting`` items replace
    it location by location.

    Raises
    ------
    ConfigError
        A malformed mounting or window (one line).
    """
    vals = vals or {}
    param = vals.get('mounting', '') or ''
    # A YAML list of items reads as well as the node's ';'-separated string.
    mountings = parse_mountings(param if isinstance(param, (str, list, tuple)) else str(param))
    mountings.update(parse_mountings(getattr(args, 'mounting', None) or []))
    window = None
    if getattr(args, 'level_from_rest', None):
        try:
            window = parse_window(args.level_from_rest)
        except ConfigError as err:
            raise ConfigError(f'--level-from-rest: {err}') from None
    keep = float(vals.get('align.saturation_mps2', 156.9) or 0.0)
    return MountingOptions(mountings, window, keep)


def plain_file_fs(fs: Any) -> float | None:
    """Return the sample rate of plain files from ``--fs`` (None for unset or 'auto')."""
    return None if fs in (None, 'auto') else parse_float(str(fs), '--fs')


def parse_float(text: str, name: str) -> float:
    """``float(text)``, or a ConfigError naming the option ``name``."""
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f'{name} {text!r} is not a number') from None


def read_recording(path: Path, overrides: Mapping[str, str], columns: list[str] | None = None,
                   fs: float | None = None, options: MountingOptions | None = None,
                   namespace: str = '/wbv') -> Recording:
    """
    Read a bag or plain accelerometer file, estimate each sensor's gravity, apply mountings.

    Parameters
    ----------
    path : Path
        Bag (rosbag2 directory, ROS 1 ``.bag``) or plain file (CSV / text).
    overrides : mapping
        Role → topic (``--topic``; bags only).
    columns : list of str, optional
        Column map of plain files (``--columns``); given, the path is read as a plain file.
    fs : float, optional
        Sample rate of plain files without a time column [Hz].
    options : MountingOptions, optional
        Mountings and levelling (default: none).
    namespace : str
        Namespace the bag was recorded under (``--namespace``; default topic layout).

    Returns
    -------
    Recording

    Raises
    ------
    BagError
        Unreadable recording; ConfigError: a mounting names a sensor it does not hold.
    """
    from wbv_ros.offline import analyze as A
    options = options or MountingOptions()
    path = Path(path)
    if columns is not None or A.is_plain_file(path):
        if not path.is_file():
            raise BagError(f'no such file: {path}')
        acc_file = A.read_accel_file(path, columns, fs)
        streams, axes = dict(acc_file.streams), dict(acc_file.axes)
        segments = [s for s in streams if s != 'platform']
    else:
        segments, streams = A.read_bag(path, overrides, namespace)
        axes = {k: ('x', 'y', 'z') for k in streams}
    unknown = [k for k in options.mountings if k not in streams]
    if unknown:
        raise ConfigError(f'--mounting {unknown[0]}: no such sensor in {path} '
                          f'({", ".join(streams)})')
    partial = [k for k in options.mountings if len(axes.get(k, ())) != 3]
    if partial:
        raise ConfigError(f'--mounting {partial[0]}: a rotation needs all three axes of '
                          f'that sensor (the file has {", ".join(axes[partial[0]])})')
    sensors: dict[str, dict[str, Any]] = {}
    warnings: list[str] = []
    out: dict[str, ImuSeries] = {}
    # Gravity is estimated over the samples every consumer keeps (the same screen: a 1e300
    # or clipped sample would make |g| inf and the JSON unwritable).
    level = options.keep_level_mps2 or SATURATION_MPS2
    for name, s in streams.items():
        mount = options.mountings.get(name)
        kept = screen_samples(name, s.t_ns, s.acc, None, level)
        g_t, g_acc = kept.t, kept.v
        est = gravity_estimate(g_t, g_acc, options.level_window_s, mount, name)
        if options.level_window_s is not None and est is None:
            a, b = options.level_window_s
            raise ConfigError(f'--level-from-rest {a:g},{b:g}: no sample of {name} in that '
                              f'window of {path}')
        if options.level_window_s is not None and est is not None:
            # Level what the mounting left: the residual gravity goes onto +z.
            first = mount or Mounting()
            resid = gravity_estimate(g_t, first.apply(g_acc), options.level_window_s,
                                     None, name)
            assert resid is not None
            mount = first.then(level_mounting(resid))
            est = gravity_estimate(g_t, g_acc, options.level_window_s, mount, name)
        sensors[name] = {'frame_id': s.frame_id,
                         'mounting': None if mount is None else mount.as_dict(),
                         'gravity': None if est is None else est.as_dict()}
        if est is not None:
            warnings.extend(est.warnings)
        if mount is not None and not mount.is_identity:
            s = ImuSeries(s.t_ns, mount.apply(s.acc, options.keep_level_mps2), s.frame_id,
                          s.record_ns)
        out[name] = s
    return Recording(str(path), segments, out, axes, sensors, warnings)


def mounting_note(options: MountingOptions) -> str:
    """One line saying which rotations were asked for ('' for none)."""
    parts = []
    if options.mountings:
        parts.append(f'mounting {describe(options.mountings)} (roll,pitch,yaw deg)')
    if options.level_window_s is not None:
        a, b = options.level_window_s
        parts.append(f'levelled from rest {a:g}-{b:g} s')
    return '; '.join(parts)


@dataclass(frozen=True)
class RecordingSource:
    """
    How to read the recordings of one command (picklable: the input of worker processes).

    Attributes
    ----------
    overrides : dict
        Role → topic (``--topic``; bags).
    columns : list of str or None
        Column map of plain files (``--columns``).
    fs : float or None
        Sample rate of plain files without a time column (``--fs``) [Hz].
    mounting : MountingOptions
        Mountings and levelling.
    namespace : str
        Namespace the bags were recorded under (``--namespace``).
    """

    overrides: dict[str, str] = field(default_factory=dict)
    columns: list[str] | None = None
    fs: float | None = None
    mounting: MountingOptions = field(default_factory=MountingOptions)
    namespace: str = '/wbv'

    def read(self, path: Path) -> Recording:
        """:func:`read_recording` with these settings."""
        return read_recording(path, self.overrides, self.columns, self.fs, self.mounting,
                              self.namespace)


def as_source(source: RecordingSource | Mapping[str, str]) -> RecordingSource:
    """Return a :class:`RecordingSource`, from one or from a bare role → topic mapping."""
    return source if isinstance(source, RecordingSource) else RecordingSource(dict(source))


def recording_source(args: argparse.Namespace, vals: Mapping[str, Any]) -> RecordingSource:
    """
    Build the :class:`RecordingSource` of ``identify`` / ``diagnose`` from their options.

    Raises
    ------
    ConfigError
        A bad ``--topic``, ``--columns``, ``--fs`` or mounting option (one line).
    """
    from wbv_ros.offline.analyze import parse_columns
    from wbv_ros.offline.bag import parse_topic_overrides
    columns = parse_columns(args.columns) if getattr(args, 'columns', None) else None
    return RecordingSource(parse_topic_overrides(args.topic), columns,
                           plain_file_fs(args.fs), mounting_options(args, vals),
                           getattr(args, 'namespace', '/wbv'))


def add_columns_option(p: argparse.ArgumentParser) -> None:
    """``--columns`` for plain accelerometer files (as in ``analyze``)."""
    p.add_argument('--columns', metavar='NAMES',
                   help='plain files (CSV / text): one name per column, e.g. t,platform.x,'
                        "head.x (location.axis, 't' = time [s], '-' = skip); without a 't' "
                        'column --fs is the sample rate')


def body_recording(source: RecordingSource | Mapping[str, str], path: str) -> Recording:
    """
    Read a recording that must hold the platform and at least one body stream (the fits).

    Raises
    ------
    BagError
        Without a platform or a body stream.
    """
    rec = as_source(source).read(Path(path))
    if not rec.with_body:
        raise BagError(f'{path}: needs a platform and a body stream (has '
                       f'{", ".join(rec.streams)}); map them with --topic or --columns')
    return rec
