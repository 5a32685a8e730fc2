# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Sensor mounting: rotate each IMU into the ISO 2631-1 basicentric axes, and check its gravity.

Every metric in wbv_ros (transmissibility, comfort, prediction) assumes that an IMU's x, y, z
are the basicentric axes of ISO 2631-1 (x back-to-chest, y right-to-left, z buttocks-to-head;
for a seat or floor IMU: fore-aft, lateral, vertical up). A head or sternum IMU is never
mounted that way. A :class:`Mounting` is the orientation of the sensor frame in those axes:

``v_iso = R @ v_sensor``

for the linear acceleration and the angular rate alike. In REP-103 / tf2 terms ``R`` is the
rotation of the static transform whose parent is the location's basicentric frame (``head_iso``,
say) and whose child is the sensor frame (the ``frame_id`` of its ``sensor_msgs/Imu``): the
roll-pitch-yaw given here are the ``--roll --pitch --yaw`` of ``static_transform_publisher``
(fixed axes x-y-z, ``R = Rz(yaw) Ry(pitch) Rx(roll)``), the quaternion is the transform's
``(x, y, z, w)``.

An accelerometer at rest measures the specific force, +g upwards (REP-145): in the sensor
frame that is ``R.T @ (0, 0, g)``. :func:`gravity_estimate` reads the tilt of the sensor's z from
vertical, its roll and pitch (yaw is not observable from gravity) and the gain error
``|g| / 9.80665`` from the mean over a rest window, and warns when gravity points down the z
axis (upside-down sensor) or lies off it by more than a few degrees. Nothing is rotated unless
a mounting is configured (:func:`parse_mountings`) or levelling from rest is asked for
(:func:`level_mounting`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.errors import ConfigError, DataError

__all__ = [
    'describe', 'FloatArray', 'GAIN_WARN', 'gravity_estimate', 'gravity_from_sums',
    'GravityEstimate', 'GravityTracker', 'IDENTITY', 'level_mounting', 'MIN_GRAVITY_FRACTION',
    'Mounting', 'parse_mounting', 'parse_mountings', 'parse_window', 'STANDARD_GRAVITY',
    'TILT_WARN_DEG'
]

STANDARD_GRAVITY = 9.80665
"""g_n [m/s²] (CGPM 1901), the reference of the gain estimate."""
TILT_WARN_DEG = 5.0
"""Angle between gravity and +z above which a sensor counts as tilted [deg]."""
GAIN_WARN = 0.02
"""Relative |g| error above which the gain is flagged (a +3 % error reads 10.10 m/s²)."""
MIN_GRAVITY_FRACTION = 0.5
"""Below this fraction of g_n the mean is not gravity (gravity-compensated output)."""

FloatArray = NDArray[np.float64]


def _rx(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Mounting:
    """
    Orientation of one sensor frame in the ISO basicentric axes (``v_iso = matrix @ v_sensor``).

    Attributes
    ----------
    matrix : ndarray (3, 3)
        Proper rotation matrix (orthonormal, det +1).
    source : str
        Where it came from: ``'rpy'``, ``'quaternion'``, ``'level_from_rest'`` or ``'identity'``.
    """

    matrix: FloatArray = field(default_factory=lambda: np.eye(3))
    source: str = 'identity'

    def __post_init__(self) -> None:
        """Check that ``matrix`` is a proper rotation; store it as float64."""
        m = np.asarray(self.matrix, dtype=np.float64)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)) \
                or not np.allclose(m @ m.T, np.eye(3), atol=1e-9) or np.linalg.det(m) < 0:
            raise ConfigError(f'mounting matrix {m.tolist()!r} is not a rotation')
        object.__setattr__(self, 'matrix', m)

    # -- constructors -----------------------------------------------------------------------
    @classmethod
    def from_rpy_deg(cls, roll: float, pitch: float, yaw: float) -> 'Mounting':
        """Roll, pitch, yaw [deg] about the fixed x, y, z axes (tf2 ``setRPY``)."""
        vals = (roll, pitch, yaw)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise ConfigError(f'roll-pitch-yaw {list(vals)!r} must be finite numbers [deg]')
        r, p, y = (math.radians(float(v)) for v in vals)
        return cls(_rz(y) @ _ry(p) @ _rx(r), 'rpy')

    @classmethod
    def from_quaternion(cls, x: float, y: float, z: float, w: float) -> 'Mounting':
        """
        Make the rotation of a unit quaternion in ROS order ``(x, y, z, w)``.

        Raises
        ------
        ConfigError
            If it is not finite or its norm is not 1 within 1 % (a typo rather than rounding).
        """
        q = np.array([x, y, z, w], dtype=np.float64)
        n = float(np.linalg.norm(q))
        if not np.all(np.isfinite(q)) or abs(n - 1.0) > 0.01:
            raise ConfigError(f'quaternion {q.tolist()!r} (x, y, z, w) must have norm 1 '
                              f'(it has {n:.4g})')
        x, y, z, w = q / n
        m = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        return cls(m, 'quaternion')

    # -- use --------------------------------------------------------------------------------
    @property
    def is_identity(self) -> bool:
        """True when the rotation does nothing (within 1e-12)."""
        return bool(np.allclose(self.matrix, np.eye(3), atol=1e-12, rtol=0.0))

    def then(self, other: 'Mounting') -> 'Mounting':
        """Compose: this rotation, then ``other`` (``other.matrix @ self.matrix``)."""
        return Mounting(other.matrix @ self.matrix, other.source if self.is_identity
                        else f'{self.source}+{other.source}')

    def apply(self, vectors: ArrayLike, keep_level: float = 0.0) -> FloatArray:
        """
        Rotate sensor-frame vectors (n, 3) - acceleration [m/s²] or angular rate [rad/s].

        Parameters
        ----------
        vectors : array_like (n, 3)
            Rows in the sensor frame.
        keep_level : float
            Rows with any sensor axis at or beyond this magnitude are passed on unrotated
            (0: none), so that the sample screen downstream still sees a clipped sample as
            clipped (a rotation would spread it below the clipping level) [same unit].

        Returns
        -------
        ndarray (n, 3)
            Rows in the ISO basicentric axes (a new array).
        """
        v = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
        out = v @ self.matrix.T
        if keep_level > 0:
            with np.errstate(invalid='ignore'):
                clipped = np.any(np.abs(v) >= keep_level, axis=1)
            if clipped.any():
                out[clipped] = v[clipped]
        return out

    def rpy_deg(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw [deg] of this rotation (pitch within ±90°)."""
        m = self.matrix
        pitch = math.asin(max(-1.0, min(1.0, -m[2, 0])))
        if abs(m[2, 0]) < 1.0 - 1e-12:
            roll = math.atan2(m[2, 1], m[2, 2])
            yaw = math.atan2(m[1, 0], m[0, 0])
        else:  # gimbal lock: yaw taken as 0
            roll = math.atan2(-m[1, 2], m[1, 1])
            yaw = 0.0
        return (math.degrees(roll), math.degrees(pitch), math.degrees(yaw))

    def quaternion(self) -> tuple[float, float, float, float]:
        """Return the rotation as a unit quaternion ``(x, y, z, w)`` with w >= 0."""
        m = self.matrix
        # Shepperd's method: the largest of the four diagonal combinations is the stable one.
        tr = float(np.trace(m))
        cand = [tr, m[0, 0], m[1, 1], m[2, 2]]
        k = int(np.argmax(cand))
        if k == 0:
            w = math.sqrt(1.0 + tr) / 2.0
            q = ((m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w),
                 (m[1, 0] - m[0, 1]) / (4 * w), w)
        else:
            i = k - 1
            j, l_ = (i + 1) % 3, (i + 2) % 3
            s = math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[l_, l_], 0.0)) * 2.0
            v = [0.0, 0.0, 0.0]
            v[i] = s / 4.0
            v[j] = (m[j, i] + m[i, j]) / s
            v[l_] = (m[l_, i] + m[i, l_]) / s
            w = (m[l_, j] - m[j, l_]) / s
            q = (v[0], v[1], v[2], w)
        if q[3] < 0:
            q = tuple(-c for c in q)  # type: ignore[assignment]
        return tuple(float(c) for c in q)  # type: ignore[return-value]

    def as_dict(self) -> dict[str, Any]:
        """JSON form: source, roll-pitch-yaw [deg], quaternion (x, y, z, w), matrix."""
        return {'source': self.source, 'rpy_deg': [round(v, 6) for v in self.rpy_deg()],
                'quaternion_xyzw': [round(v, 9) for v in self.quaternion()],
                'matrix': [[round(float(v), 12) for v in row] for row in self.matrix]}


IDENTITY = Mounting()


def parse_mounting(text: str) -> Mounting:
    """
    One mounting value: ``R,P,Y`` (roll, pitch, yaw in degrees) or ``quat:X,Y,Z,W``.

    Raises
    ------
    ConfigError
        Naming the bad value.
    """
    body = text.strip()
    kind = 'rpy'
    for prefix in ('quat:', 'q:', 'rpy:'):
        if body.lower().startswith(prefix):
            kind = 'quat' if prefix != 'rpy:' else 'rpy'
            body = body[len(prefix):]
            break
    try:
        nums = [float(x) for x in body.replace(' ', '').split(',')]
    except ValueError:
        nums = []
    want = 4 if kind == 'quat' else 3
    if len(nums) != want or not all(math.isfinite(v) for v in nums):
        raise ConfigError(f'mounting {text!r} must be roll,pitch,yaw in degrees (e.g. 0,90,0) '
                          'or quat:x,y,z,w')
    return Mounting.from_quaternion(*nums) if kind == 'quat' else Mounting.from_rpy_deg(*nums)


def parse_mountings(items: str | Iterable[str],
                    known: Sequence[str] | None = None) -> dict[str, Mounting]:
    """
    Parse ``location=value`` items (command line or node parameter) into mountings.

    Parameters
    ----------
    items : str or iterable of str
        ``'head=0,90,0'`` items; a single string may hold several separated by ``;`` or
        blanks (the node parameter ``mounting: "head=0,90,0; platform=0,0,180"``).
    known : sequence of str, optional
        Location names that may be named (others are refused).

    Returns
    -------
    dict
        Location → :class:`Mounting` (identity rotations left out: nothing to do).

    Raises
    ------
    ConfigError
        A malformed item, an unknown or repeated location.
    """
    if isinstance(items, str):
        items = [p for chunk in items.split(';') for p in chunk.split()]
    out: dict[str, Mounting] = {}
    seen = set()
    for item in items:
        item = item.strip()
        if not item:
            continue
        loc, sep, value = item.partition('=')
        loc = loc.strip()
        if not sep or not loc or not loc.replace('_', '').isalnum():
            raise ConfigError(f'mounting {item!r} must look like location=roll,pitch,yaw '
                              '(degrees, e.g. head=0,90,0) or location=quat:x,y,z,w')
        if loc in seen:
            raise ConfigError(f'mounting: {loc!r} given twice')
        seen.add(loc)
        if known is not None and loc not in known:
            raise ConfigError(f'mounting: {loc!r} is not a sensor here ({", ".join(known)})')
        try:
            m = parse_mounting(value)
        except ConfigError as err:
            raise ConfigError(f'mounting {loc}: {err}') from None
        if not m.is_identity:
            out[loc] = m
    return out


def parse_window(text: str | Sequence[float]) -> tuple[float, float]:
    """
    Parse a rest window ``start,end`` [s] from the first sample (``'0,5'``; ``'N'``: 0..N).

    Raises
    ------
    ConfigError
        Unless 0 <= start < end.
    """
    if isinstance(text, str):
        try:
            vals = [float(x) for x in text.split(',')]
        except ValueError:
            vals = []
    else:
        vals = [float(x) for x in text]
    if len(vals) == 1:
        vals = [0.0, vals[0]]
    if len(vals) != 2 or not all(math.isfinite(v) for v in vals) \
            or not 0.0 <= vals[0] < vals[1]:
        raise ConfigError(f'rest window {text!r} must be start,end in seconds from the first '
                          'sample with 0 <= start < end (e.g. 0,5)')
    return (vals[0], vals[1])


# ------------------------------------------------------------------------------ gravity
@dataclass(frozen=True)
class GravityEstimate:
    """
    Gravity seen by one sensor over a rest window, and what it says about the mounting.

    Attributes
    ----------
    vector : tuple of float
        Mean specific force in the sensor frame [m/s²].
    magnitude_mps2 : float
        Its norm [m/s²].
    gain : float
        ``magnitude / 9.80665`` (1.03: the sensor reads 3 % high).
    tilt_deg : float
        Angle between the mean and the sensor's +z [deg] (180: upside down).
    roll_deg, pitch_deg : float
        The roll and pitch of the sensor in the ISO axes that explain it (yaw unobservable)
        [deg]; ``level_mounting`` rotates by them.
    std_mps2 : float
        Vector-sum standard deviation over the window [m/s²] (large: not at rest).
    window_s : tuple of float
        Window used, from the first sample [s].
    samples : int
        Finite samples in the window.
    residual_tilt_deg : float or None
        Tilt after the configured mounting (None: no mounting).
    warnings : tuple of str
        One line each: upside down, tilted, gain error (judged after the mounting).
    """

    vector: tuple[float, float, float]
    magnitude_mps2: float
    gain: float
    tilt_deg: float
    roll_deg: float
    pitch_deg: float
    std_mps2: float
    window_s: tuple[float, float]
    samples: int
    residual_tilt_deg: float | None = None
    warnings: tuple[str, ...] = ()

    @property
    def has_gravity(self) -> bool:
        """False when the mean is far below g (gravity removed by the driver, or no rest)."""
        return self.magnitude_mps2 >= MIN_GRAVITY_FRACTION * STANDARD_GRAVITY

    def as_dict(self) -> dict[str, Any]:
        """JSON form (plain floats)."""
        return {'vector_mps2': [float(v) for v in self.vector],
                'magnitude_mps2': float(self.magnitude_mps2), 'gain': float(self.gain),
                'gain_error_percent': 100.0 * (float(self.gain) - 1.0),
                'tilt_deg': float(self.tilt_deg), 'roll_deg': float(self.roll_deg),
                'pitch_deg': float(self.pitch_deg), 'std_mps2': float(self.std_mps2),
                'window_s': [float(v) for v in self.window_s], 'samples': int(self.samples),
                'residual_tilt_deg': None if self.residual_tilt_deg is None
                else float(self.residual_tilt_deg),
                'has_gravity': self.has_gravity, 'warnings': list(self.warnings)}

    def diagnostic_values(self) -> dict[str, Any]:
        """Flat key/values for a ``/diagnostics`` status."""
        return {'gravity_x_mps2': self.vector[0], 'gravity_y_mps2': self.vector[1],
                'gravity_z_mps2': self.vector[2], 'gravity_gain': self.gain,
                'gravity_tilt_deg': self.tilt_deg, 'gravity_roll_deg': self.roll_deg,
                'gravity_pitch_deg': self.pitch_deg,
                'gravity_residual_tilt_deg': '' if self.residual_tilt_deg is None
                else self.residual_tilt_deg,
                'gravity_warning': '; '.join(self.warnings) or 'no'}


def _angles(g: FloatArray) -> tuple[float, float, float]:
    """Tilt from +z, roll and pitch [deg] of a specific-force vector."""
    n = float(np.linalg.norm(g))
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, g[2] / n)))) if n > 0 else math.nan
    roll = math.degrees(math.atan2(g[1], g[2]))
    pitch = math.degrees(math.atan2(-g[0], math.hypot(g[1], g[2])))
    return tilt, roll, pitch


def gravity_from_sums(n: int, s1: ArrayLike, s2: ArrayLike, window_s: tuple[float, float],
                      mounting: Mounting | None = None, name: str = 'sensor',
                      tilt_warn_deg: float = TILT_WARN_DEG,
                      gain_warn: float = GAIN_WARN) -> GravityEstimate | None:
    """
    :class:`GravityEstimate` from running sums (count, sum and sum of squares per axis).

    The live nodes accumulate the sums sample by sample (:class:`GravityTracker`); offline
    :func:`gravity_estimate` takes them over a window. None when ``n`` is 0.
    """
    if n <= 0:
        return None
    s1 = np.asarray(s1, dtype=np.float64)
    s2 = np.asarray(s2, dtype=np.float64)
    g = s1 / n
    var = np.maximum(s2 / n - g * g, 0.0)
    mag = float(np.linalg.norm(g))
    tilt, roll, pitch = _angles(g)
    resid = None
    g_iso = g
    if mounting is not None and not mounting.is_identity:
        g_iso = mounting.matrix @ g
        resid = _angles(g_iso)[0]
    vec = (float(g[0]), float(g[1]), float(g[2]))
    est = GravityEstimate(vec, mag, mag / STANDARD_GRAVITY, tilt, roll, pitch,
                          float(math.sqrt(var.sum())), window_s, int(n), resid)
    warnings = []
    if est.has_gravity:
        t_iso = tilt if resid is None else resid
        after = ' after the mounting' if resid is not None else ''
        if g_iso[2] < 0:
            warnings.append(f'{name}: gravity points down the z axis{after} (z = '
                            f'{g_iso[2]:.2f} m/s^2, tilt {t_iso:.0f} deg): upside-down '
                            'sensor? ISO z is up; give a mounting (e.g. '
                            f'--mounting {name}=180,0,0) or --level-from-rest')
        elif t_iso > tilt_warn_deg:
            warnings.append(f'{name}: gravity lies {t_iso:.1f} deg off the z axis{after} '
                            f'(roll {roll:.1f}, pitch {pitch:.1f} deg): tilted sensor? give '
                            'a mounting or --level-from-rest')
        if abs(est.gain - 1.0) > gain_warn:
            warnings.append(f'{name}: |g| = {mag:.2f} m/s^2, {100 * (est.gain - 1):+.1f} % '
                            'from 9.81: check the sensor gain (calibration)')
    return GravityEstimate(**{**est.__dict__, 'warnings': tuple(warnings)})


def gravity_estimate(t_ns: ArrayLike, acc: ArrayLike,
                     window_s: tuple[float, float] | None = None,
                     mounting: Mounting | None = None, name: str = 'sensor',
                     tilt_warn_deg: float = TILT_WARN_DEG) -> GravityEstimate | None:
    """
    Gravity of one recorded stream over a rest window (default: the whole recording).

    Parameters
    ----------
    t_ns : array_like of int (n,)
        Stamps [ns].
    acc : array_like (n, 3)
        Raw sensor-frame accelerations [m/s²] (before any mounting).
    window_s : (float, float), optional
        ``(start, end)`` from the first stamp [s]; None: everything. Over a vibration
        recording the mean is gravity too (the vibration has zero mean), only noisier.
    mounting : Mounting, optional
        The configured mounting: the warnings are judged after it.
    name : str
        Sensor name for the warnings.
    tilt_warn_deg : float
        Tilt that counts as "off the z axis" [deg].

    Returns
    -------
    GravityEstimate or None
        None when the window holds no finite sample.

    Raises
    ------
    DataError
        If the stamps and samples differ in number.
    """
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
    if t.size != a.shape[0]:
        raise DataError(f'{name}: {t.size} stamps but {a.shape[0]} samples')
    if t.size == 0:
        return None
    t0 = int(t.min())
    if window_s is None:
        sel = np.ones(t.size, bool)
        window_s = (0.0, (int(t.max()) - t0) / 1e9)
    else:
        rel = (t - t0) / 1e9
        sel = (rel >= window_s[0]) & (rel <= window_s[1])
    sel &= np.all(np.isfinite(a), axis=1)
    v = a[sel]
    return gravity_from_sums(int(v.shape[0]), v.sum(axis=0), (v * v).sum(axis=0),
                             (float(window_s[0]), float(window_s[1])), mounting, name,
                             tilt_warn_deg)


def level_mounting(est: GravityEstimate) -> Mounting:
    """
    Find the rotation that brings the estimated gravity onto +z: roll and pitch, yaw 0.

    Raises
    ------
    DataError
        If the estimate holds no gravity (the mean is far below g).
    """
    if not est.has_gravity:
        raise DataError(f'cannot level from rest: the mean is {est.magnitude_mps2:.2f} m/s^2, '
                        'not gravity (gravity-compensated data, or no rest in the window)')
    m = Mounting.from_rpy_deg(est.roll_deg, est.pitch_deg, 0.0)
    return Mounting(m.matrix, 'level_from_rest')


class GravityTracker:
    """
    Running gravity estimate of one live stream over the first ``window_s`` of its samples.

    Parameters
    ----------
    name : str
        Sensor name (for the warnings).
    window_s : float
        Length of the rest window from the first sample [s]; 0: every sample.
    mounting : Mounting, optional
        The configured mounting (warnings judged after it).
    """

    def __init__(self, name: str, window_s: float = 10.0,
                 mounting: Mounting | None = None) -> None:
        self.name = name
        self.window_s = float(window_s)
        self.mounting = mounting
        self._t0: int | None = None
        self._n = 0
        self._s1 = np.zeros(3)
        self._s2 = np.zeros(3)
        self._t_last = 0

    def push(self, t_ns: NDArray[np.int64], acc: FloatArray) -> None:
        """Add raw sensor-frame samples (stamps [ns], accelerations (n, 3) [m/s²])."""
        if t_ns.size == 0:
            return
        if self._t0 is None:
            self._t0 = int(t_ns[0])
        sel = np.all(np.isfinite(acc), axis=1)
        if self.window_s > 0:
            sel &= (t_ns - self._t0) <= int(self.window_s * 1e9)
        v = acc[sel]
        if v.size:
            self._n += int(v.shape[0])
            self._s1 += v.sum(axis=0)
            self._s2 += (v * v).sum(axis=0)
            self._t_last = int(t_ns[sel][-1])

    def estimate(self) -> GravityEstimate | None:
        """Return the estimate so far (None before the first sample)."""
        if self._t0 is None:
            return None
        return gravity_from_sums(self._n, self._s1, self._s2,
                                 (0.0, (self._t_last - self._t0) / 1e9), self.mounting,
                                 self.name)


def describe(mountings: Mapping[str, Mounting]) -> str:
    """``head=0,90,0; platform=0,0,180`` (degrees, rounded) for messages."""
    return '; '.join(f'{k}=' + ','.join(f'{v:.6g}' for v in m.rpy_deg())
                     for k, m in mountings.items())
