# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Time-domain recordings of a truth mechanism, with what real IMU recordings carry, into bags.

Chain: platform acceleration in the world frame (flat band-limited, pink, or a real vehicle
floor recording read at run time) at ``FS_SIM`` -> support frame (inclined support) ->
exact first-order-hold simulation of the linearised Lagrangian (delayed reflex loop by
explicit recursion) with unmeasured physiological forces (breathing on the torso, postural
torque) -> absolute acceleration at each IMU point (lever arm in the kinematics) -> skin
motion under the sensor (pink 0.2-30 Hz) -> specific force in the sensor frame (gravity on
z, mount tilt, gain error, a notch) -> each IMU's own anti-alias filter, rate, sample clock
(phase, ppm drift), noise density and bias, angular rate on the body IMUs -> header stamps
(residual clock offset after the driver's sync, +/-0.5 ms jitter, a sensor latency when it
is the effect) and log times (transport lag) -> a rosbag2 bag (Jazzy typestore) written
with ``rosbags`` message by message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import shutil
import tempfile
from typing import Any

import numpy as np
import scipy.signal

from truthgen.mechanics import G, Mechanism, simulate_linear, Vec
from truthgen.structures import reflex_feedback, support_rotation

FS_SIM = 2000.0
_REPO = Path(__file__).resolve().parents[2]
#: The real vehicle floor recordings (../shared/realdata beside the checkout or its parent).
REALDATA = next((p / 'shared' / 'realdata' / 'bratislava_transit_500hz'
                 for p in (_REPO.parent, _REPO.parent.parent)
                 if (p / 'shared' / 'realdata').is_dir()),
                _REPO.parent / 'shared' / 'realdata' / 'bratislava_transit_500hz')
VEHICLE_FILES = ('L35_1915_Borska_Zaluhy.csv', 'L3_Pionierska_RacianskeMyto.csv')


# ------------------------------------------------------------------------------ signals
def band_noise(rng: np.random.Generator, n: int, fs: float, lo: float, hi: float,
               slope: float = 0.0) -> Vec:
    """Gaussian noise with PSD ~ f^slope inside [lo, hi] Hz (0: flat, -1: pink), unit rms."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    shape = np.zeros_like(f)
    inside = (f >= lo) & (f <= hi)
    shape[inside] = f[inside] ** (slope / 2.0)
    # smooth band edges (4th-order skirts) instead of a brick wall
    edge = (f > 0) & ~inside
    shape[edge] = (np.minimum(f[edge] / lo, hi / f[edge]) ** 4) * np.clip(
        f[edge], lo, hi) ** (slope / 2.0)
    x = np.fft.irfft(spec * shape, n)
    return x / np.std(x)


def vehicle_floor(rng: np.random.Generator, n: int, fs: float) -> Vec:
    """
    Draw the (n, 3) floor acceleration of a real tram/bus ride, resampled to ``fs``.

    500 Hz CSV, x y z, gravity removed by a 0.3 Hz high-pass; a random window.
    """
    name = VEHICLE_FILES[int(rng.integers(len(VEHICLE_FILES)))]
    raw = np.loadtxt(REALDATA / name, skiprows=1)
    up = int(round(fs / 500.0))
    need = int(math.ceil(n / up)) + 1000
    if raw.shape[0] < need:
        raise ValueError(f'{name}: {raw.shape[0] / 500:.0f} s is shorter than the record')
    start = int(rng.integers(0, raw.shape[0] - need + 1))
    seg = raw[start:start + need] - raw[start:start + need].mean(axis=0)
    sos = scipy.signal.butter(2, 0.3, 'highpass', fs=500.0, output='sos')
    seg = scipy.signal.sosfiltfilt(sos, seg, axis=0)
    out = scipy.signal.resample_poly(seg, up, 1, axis=0)
    return out[500 * up:500 * up + n]


@dataclass
class ImuSpec:
    """One IMU: rate and the imperfections of a real unit."""

    rate_hz: float
    noise_ug_rthz: float = 150.0
    bias_mps2: float = 0.05
    tilt_deg: float = 0.0          # mount tilt about y (x towards z)
    gain: float = 1.0              # scale error on all axes
    notch_hz: float = 0.0          # a mechanical mount resonance / filter notch (z)
    notch_q: float = 5.0
    latency_s: float = 0.0         # an uncorrected stream latency
    sync_error_s: float = 1e-4     # residual clock offset after the driver's sync (max)
    jitter_s: float = 5e-4         # stamp jitter (uniform +/-)
    ppm: float = 50.0              # sample-clock drift (max, each unit its own)


@dataclass
class Realities:
    """What a lab recording carries besides the dynamics."""

    skin_rms: float = 0.05          # [m/s^2] pink 0.2-30 Hz per axis at each body IMU
    breathing_n: float = 4.0        # [N] breathing force on the torso (supine)
    breathing_hz: float = 0.25
    postural_nm: float = 0.05       # [N m] rms postural torque at the neck (pink 0.1-3 Hz)
    gravity_projection: bool = False  # the IMU frame turns with the segment (no attitude
    #                                   compensation): g * pitch leaks into x
    log_lag_s: float = 0.002        # mean transport lag of the log time


@dataclass
class Recording:
    """Sampled streams: role -> (stamps ns, acc (n, 3), gyro (n, 3), record ns)."""

    streams: dict[str, tuple[Vec, Vec, Vec, Vec]]
    meta: dict[str, Any] = field(default_factory=dict)


def _disturbance(mech: Mechanism, rng: np.random.Generator, nt: int,
                 real: Realities) -> tuple[Vec, Vec]:
    """Generalised forces of the unmeasured physiology: (D (n, k), signals (nt, k))."""
    cols, sigs = [], []
    t = np.arange(nt) / FS_SIM
    if 'torso.z' in mech.coords and real.breathing_n > 0:
        d = np.zeros(mech.n)
        d[mech.index('torso.z')] = 1.0
        # breathing: slowly wandering rate, a second harmonic
        f_inst = real.breathing_hz * (1 + 0.1 * band_noise(rng, nt, FS_SIM, 0.005, 0.05))
        ph = 2 * np.pi * np.cumsum(f_inst) / FS_SIM
        cols.append(d)
        sigs.append(real.breathing_n * (np.sin(ph) + 0.3 * np.sin(2 * ph + 1.0)))
    if real.postural_nm > 0:
        d = np.zeros(mech.n)
        for c, s in (('headneck.pitch', 1.0), ('neck.pitch', 1.0), ('head.pitch', 1.0),
                     ('torso.pitch', -1.0)):
            if c in mech.coords:
                d[mech.index(c)] = s
        cols.append(d)
        sigs.append(real.postural_nm * band_noise(rng, nt, FS_SIM, 0.1, 3.0, -1.0))
    if not cols:
        return np.zeros((mech.n, 0)), np.zeros((nt, 0))
    _ = t
    return np.column_stack(cols), np.column_stack(sigs)


def respond(mech: Mechanism, fx: dict[str, Any], a_world: Vec, rng: np.random.Generator,
            real: Realities) -> dict[str, tuple[Vec, Vec]]:
    """
    Simulate the body IMU signals at ``FS_SIM`` before the sensor.

    Specific force in the support frame with the skin motion (nt, 3) and the angular rate about y
    (nt,), per sensor.
    """
    m, c, k, b = mech.matrices()
    n = mech.n
    nt = a_world.shape[0]
    rot = support_rotation(fx)
    a_s = a_world @ rot                       # rows: R^T a
    dmat, dsig = _disturbance(mech, rng, nt, real)
    minv = np.linalg.inv(m)
    amat = np.zeros((2 * n, 2 * n))
    amat[:n, n:] = np.eye(n)
    amat[n:, :n] = -minv @ k
    amat[n:, n:] = -minv @ c
    bin_ = np.hstack([b, dmat])
    bmat = np.vstack([np.zeros((n, bin_.shape[1])), minv @ bin_])
    u = np.hstack([a_s, dsig])
    fb = reflex_feedback(mech, fx)
    feedback = None
    if fb is not None:
        fmat = np.vstack([np.zeros((n, 2 * n)), minv @ fb[0]])
        feedback = (fmat, int(round(fb[1] * FS_SIM)))
    x = simulate_linear(amat, bmat, u, FS_SIM, feedback)
    q, qd = x[:, :n], x[:, n:]
    qdd = (-q @ k.T - qd @ c.T + u @ bin_.T) @ minv.T
    if feedback is not None:
        d = feedback[1]
        xd = np.vstack([np.zeros((d, 2 * n)), x[:-d]])
        qdd += xd @ fb[0].T @ minv.T
    out = {}
    g_s = rot.T @ np.array([0.0, 0.0, G])
    for name, (jac, ang) in mech.sensor_maps().items():
        acc = a_s + qdd @ jac.T + g_s[None, :]
        acc += real.skin_rms * np.column_stack(
            [band_noise(rng, nt, FS_SIM, 0.2, 30.0, -1.0) for _ in range(3)])
        pitch = q @ ang
        if real.gravity_projection:
            acc[:, 0] += G * pitch
        out[name] = (acc, qd @ ang)
    return out


def sample(sig: Vec, gyro: Vec | None, spec: ImuSpec, rng: np.random.Generator,
           t0_ns: int, duration_s: float, settle_s: float, real: Realities
           ) -> tuple[Vec, Vec, Vec, Vec]:
    """One IMU's samples of a ``FS_SIM`` specific-force signal (stamps ns, acc, gyro, log)."""
    tilt = math.radians(spec.tilt_deg)
    ct, st = math.cos(tilt), math.sin(tilt)
    rot = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])  # mount tilt
    sig = sig @ rot.T * spec.gain
    if spec.notch_hz > 0:
        bn, an = scipy.signal.iirnotch(spec.notch_hz, spec.notch_q, fs=FS_SIM)
        sig[:, 2] = scipy.signal.lfilter(bn, an, sig[:, 2])
    # the IMU's own anti-alias filter (digital low-pass, linear phase: zero-phase here)
    sos = scipy.signal.butter(4, min(0.4 * spec.rate_hz, 0.45 * FS_SIM), fs=FS_SIM,
                              output='sos')
    sig = scipy.signal.sosfiltfilt(sos, sig, axis=0)
    rate = spec.rate_hz * (1.0 + spec.ppm * 1e-6 * rng.uniform(-1, 1))
    phase = rng.uniform(0, 1.0 / rate)
    t_true = settle_s + phase + np.arange(int(duration_s * rate) - 1) / rate
    t_grid = np.arange(sig.shape[0]) / FS_SIM
    acc = np.column_stack([np.interp(t_true, t_grid, sig[:, j]) for j in range(3)])
    sd = spec.noise_ug_rthz * 1e-6 * G * math.sqrt(spec.rate_hz / 2.0)
    acc += sd * rng.standard_normal(acc.shape)
    acc += spec.bias_mps2 * rng.uniform(-1, 1, 3)[None, :]
    gy = np.zeros_like(acc)
    if gyro is not None:
        gy[:, 1] = np.interp(t_true, t_grid, gyro)
    gy += 0.005 * rng.standard_normal(gy.shape) + 0.002 * rng.uniform(-1, 1, 3)
    sync = spec.sync_error_s * rng.uniform(-1, 1)
    stamp = (t_true - settle_s) + sync + spec.latency_s + spec.jitter_s * rng.uniform(
        -1, 1, t_true.size)
    t_ns = t0_ns + np.round(stamp * 1e9).astype(np.int64)
    t_ns = np.maximum.accumulate(t_ns)
    lag = (0.5e-3 + rng.exponential(real.log_lag_s, t_ns.size)) * 1e9
    rec = np.maximum.accumulate(t_ns + lag.astype(np.int64))
    return t_ns, acc, gy, rec


def excitation(kind: str, rng: np.random.Generator, nt: int, rms: tuple[float, float, float]
               ) -> Vec:
    """(nt, 3) world platform acceleration [m/s^2]: 'flat', 'pink' or 'vehicle'."""
    if kind == 'vehicle':
        a = vehicle_floor(rng, nt, FS_SIM)
        a = a / np.maximum(np.std(a, axis=0), 1e-9)
    else:
        slope = 0.0 if kind == 'flat' else -1.0
        a = np.column_stack([band_noise(rng, nt, FS_SIM, 0.3, 25.0, slope) for _ in range(3)])
    return a * np.asarray(rms)[None, :]


def record(mech: Mechanism, fx: dict[str, Any], *, duration_s: float, seed: int,
           kind: str = 'flat', rms: tuple[float, float, float] = (0.15, 0.15, 1.0),
           platform: ImuSpec | None = None, body: dict[str, ImuSpec] | None = None,
           real: Realities | None = None, settle_s: float = 5.0,
           t0_ns: int = 1_760_000_000 * 10 ** 9) -> Recording:
    """
    Simulate one recording of ``mech`` with effects ``fx``.

    Parameters
    ----------
    duration_s : float
        Recorded length [s] (after ``settle_s`` dropped).
    kind : {'flat', 'pink', 'vehicle'}
        Platform excitation.
    rms : (x, y, z)
        Platform acceleration r.m.s. per world axis [m/s^2].
    platform, body : ImuSpec
        The platform IMU and the body IMUs (by sensor name; a missing one is not recorded).
    """
    rng = np.random.default_rng(seed)
    real = real or Realities()
    nt = int(round((duration_s + settle_s + 1.0) * FS_SIM))
    a_w = excitation(kind, rng, nt, rms)
    body = body if body is not None else {s.name: ImuSpec(200.0) for s in mech.sensors}
    sig = respond(mech, fx, a_w, rng, real)
    platform = platform or ImuSpec(200.0)
    streams = {'platform': sample(a_w + np.array([0.0, 0.0, G]), None, platform, rng, t0_ns,
                                  duration_s, settle_s, real)}
    for name, spec in body.items():
        acc, gyro = sig[name]
        streams[name] = sample(acc, gyro, spec, rng, t0_ns, duration_s, settle_s, real)
    return Recording(streams, {'seed': seed, 'kind': kind, 'rms': list(rms),
                               'duration_s': duration_s})


# ------------------------------------------------------------------------------ bags
def write_bag(path: Path, rec: Recording, storage: str = 'sqlite3',
              namespace: str = '/wbv') -> Path:
    """
    Write a recording as a rosbag2 bag, messages in log-time order.

    Jazzy ``sensor_msgs/msg/Imu``, orientation unknown, angular velocity and linear acceleration.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    imu_t = store.types['sensor_msgs/msg/Imu']
    hdr_t = store.types['std_msgs/msg/Header']
    time_t = store.types['builtin_interfaces/msg/Time']
    quat_t = store.types['geometry_msgs/msg/Quaternion']
    vec_t = store.types['geometry_msgs/msg/Vector3']
    path = Path(path)
    if path.exists():
        shutil.rmtree(path)
    tmp = Path(tempfile.mkdtemp(prefix='.truth-bag-', dir=path.parent))
    inner = tmp / path.name
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    cov_none = np.zeros(9)
    cov_none[0] = -1.0
    try:
        with Writer(inner, version=9, storage_plugin=plugin) as writer:
            items = []
            for role, (t_ns, acc, gyro, rec_ns) in rec.streams.items():
                topic = f'{namespace}/platform/imu' if role == 'platform' else \
                    f'{namespace}/body/{role}/imu'
                conn = writer.add_connection(topic, imu_t.__msgtype__, typestore=store)
                cov_a = np.eye(3).ravel() * 1e-4
                cov_g = np.eye(3).ravel() * 2.5e-5
                for i in range(t_ns.size):
                    msg = imu_t(
                        header=hdr_t(stamp=time_t(sec=int(t_ns[i] // 10 ** 9),
                                                  nanosec=int(t_ns[i] % 10 ** 9)),
                                     frame_id=f'{role}_imu'),
                        orientation=quat_t(x=0.0, y=0.0, z=0.0, w=1.0),
                        orientation_covariance=cov_none,
                        angular_velocity=vec_t(x=float(gyro[i, 0]), y=float(gyro[i, 1]),
                                               z=float(gyro[i, 2])),
                        angular_velocity_covariance=cov_g,
                        linear_acceleration=vec_t(x=float(acc[i, 0]), y=float(acc[i, 1]),
                                                  z=float(acc[i, 2])),
                        linear_acceleration_covariance=cov_a)
                    items.append((int(rec_ns[i]), conn,
                                  store.serialize_cdr(msg, imu_t.__msgtype__)))
            items.sort(key=lambda it: it[0])
            for t, conn, data in items:
                writer.write(conn, t, data)
        inner.rename(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
