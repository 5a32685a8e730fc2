# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The one Imu codec against rosbags' serializer, byte for byte, and on malformed bytes."""

from __future__ import annotations

import dataclasses
import re
import struct

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores

from wbv_ros.core.errors import DataError
from wbv_ros.offline.imucodec import (
    decode,
    decode_many,
    encode,
    encode_many,
    imu_sample,
    IMU_TYPE,
    ImuCodecError,
    ImuMessage,
    ImuTemplate,
)

STORE = get_typestore(Stores.ROS2_JAZZY)
# Every padding after the frame_id (lengths 0..16 with the NUL), and multi-byte UTF-8.
FRAMES = ['', 'a', 'ab', 'imu', 'abcd', 'a' * 5, 'a' * 6, 'a' * 7, 'head_imu', 'a' * 12,
          'a' * 13, 'a' * 16, 'tête_ß']


def _random_msg(rng: np.random.Generator, frame: str) -> ImuMessage:
    sec = int(rng.integers(-2 ** 31, 2 ** 31))
    return ImuMessage(t_ns=sec * 10 ** 9 + int(rng.integers(0, 10 ** 9)), frame_id=frame,
                      orientation=tuple(rng.standard_normal(4)),
                      orientation_covariance=tuple(rng.standard_normal(9)),
                      angular_velocity=tuple(rng.standard_normal(3)),
                      angular_velocity_covariance=tuple(rng.standard_normal(9)),
                      linear_acceleration=tuple(rng.standard_normal(3) * 10),
                      linear_acceleration_covariance=tuple(rng.standard_normal(9)))


def _rosbags(m: ImuMessage, store: object = STORE) -> object:
    T = store.types  # type: ignore[attr-defined]
    sec, nsec = divmod(m.t_ns, 10 ** 9)
    stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
    header = T['std_msgs/msg/Header'](stamp=stamp, frame_id=m.frame_id) if store is STORE \
        else T['std_msgs/msg/Header'](seq=7, stamp=stamp, frame_id=m.frame_id)
    return T[IMU_TYPE](
        header=header,
        orientation=T['geometry_msgs/msg/Quaternion'](*m.orientation),
        orientation_covariance=np.array(m.orientation_covariance),
        angular_velocity=T['geometry_msgs/msg/Vector3'](*m.angular_velocity),
        angular_velocity_covariance=np.array(m.angular_velocity_covariance),
        linear_acceleration=T['geometry_msgs/msg/Vector3'](*m.linear_acceleration),
        linear_acceleration_covariance=np.array(m.linear_acceleration_covariance))


@pytest.mark.parametrize('little', [True, False])
@pytest.mark.parametrize('frame', FRAMES)
def test_encode_decode_equal_rosbags(frame, little):
    rng = np.random.default_rng(len(frame) + 100 * little)
    m = _random_msg(rng, frame)
    ref = bytes(STORE.serialize_cdr(_rosbags(m), IMU_TYPE, little_endian=little))
    assert encode(m, little_endian=little) == ref
    assert decode(ref) == m
    t, x, y, z = imu_sample(ref)
    assert (t, x, y, z) == (m.t_ns, *m.linear_acceleration)
    back = STORE.deserialize_cdr(encode(m, little), IMU_TYPE)
    assert back.header.frame_id == frame and back.linear_acceleration.z == m.linear_acceleration[2]


def test_ros1_decode_equals_rosbags():
    rng = np.random.default_rng(5)
    msgs = [_random_msg(rng, f) for f in FRAMES]
    msgs = [ImuMessage(**{**m.__dict__, 't_ns': abs(m.t_ns)}) for m in msgs]  # uint32 sec
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    raws = [bytes(ros1.serialize_ros1(_rosbags(m, ros1), IMU_TYPE)) for m in msgs]
    for m, raw in zip(msgs, raws):
        assert decode(raw, ros1=True) == m
    batch = decode_many(raws, ros1=True)
    assert batch.t_ns.tolist() == [m.t_ns for m in msgs]
    assert batch.acc.tolist() == [list(m.linear_acceleration) for m in msgs]
    assert batch.frame_id == FRAMES[0]


def test_decode_many_mixed_lengths_and_byte_orders_equals_one_by_one():
    rng = np.random.default_rng(7)
    msgs = [_random_msg(rng, FRAMES[int(i)]) for i in rng.integers(0, len(FRAMES), 200)]
    raws = [encode(m, little_endian=bool(rng.integers(0, 2))) for m in msgs]
    batch = decode_many(raws)
    assert batch.bad.size == 0 and batch.frame_id == msgs[0].frame_id
    np.testing.assert_array_equal(batch.t_ns, [m.t_ns for m in msgs])
    np.testing.assert_array_equal(batch.acc, [m.linear_acceleration for m in msgs])


@pytest.mark.parametrize('frame', ['', 'imu', 'a' * 13])
def test_encode_many_equals_encode(frame):
    rng = np.random.default_rng(3)
    t = np.sort(rng.integers(-2 ** 31 * 10 ** 9, (2 ** 31 - 1) * 10 ** 9, 5))
    acc = rng.standard_normal((5, 3))
    for raw, ti, ai in zip(encode_many(t, acc, frame, 0.01), t, acc):
        cov = (0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01)
        m = ImuMessage(int(ti), frame, linear_acceleration=tuple(ai),
                       linear_acceleration_covariance=cov)
        assert raw == encode(m)
        assert raw == bytes(STORE.serialize_cdr(_rosbags(m), IMU_TYPE))


def test_stamp_outside_int32_seconds_is_refused():
    with pytest.raises(ImuCodecError, match='int32'):
        encode(ImuMessage(t_ns=2 ** 31 * 10 ** 9))
    with pytest.raises(ImuCodecError, match='int32'):
        encode_many(np.array([2 ** 31 * 10 ** 9]), np.zeros((1, 3)))


GOOD = encode(ImuMessage(1_700_000_000_123_456_789, 'imu', linear_acceleration=(1., 2., 3.)))
MALFORMED = {
    'empty': (b'', 'shorter than the 4-byte CDR header'),
    'five bytes': (b'\0\1\0\0\7', '5 bytes'),
    'wrong header': (b'\0\7' + GOOD[2:], 'encapsulation 0007'),
    'not cdr': (b'\xff\xfe' + GOOD[2:], 'encapsulation fffe'),
    'truncated by one': (GOOD[:-1], '315 bytes.*has 316'),
    'truncated to the header': (GOOD[:40], '40 bytes'),
    'absurd frame_id length': (GOOD[:12] + struct.pack('<I', 2 ** 32 - 1) + GOOD[16:],
                               'frame_id length 4294967295 exceeds'),
    'frame_id without NUL': (GOOD[:16] + b'imux' + GOOD[20:], 'NUL'),
    'frame_id length off by 8': (GOOD[:12] + struct.pack('<I', 12) + GOOD[16:], 'has 324'),
    'four bytes too many': (GOOD + b'\0' * 4, '320 bytes'),
}


@pytest.mark.parametrize('case', sorted(MALFORMED))
def test_malformed_raises_one_project_error_saying_what(case):
    raw, what = MALFORMED[case]
    for call in (decode, imu_sample):
        with pytest.raises(ImuCodecError, match=what) as err:
            call(raw)
        assert isinstance(err.value, DataError)
    with pytest.raises(ImuCodecError, match=what) as err:
        decode_many([GOOD, GOOD, raw, GOOD, raw])
    assert err.value.index == 2 and err.value.count == 2
    batch = decode_many([GOOD, raw, GOOD], strict=False)
    assert batch.bad.tolist() == [1] and batch.t_ns.size == 2 and re.search(what, batch.reason)
    assert batch.acc.tolist() == [[1., 2., 3.]] * 2


def test_up_to_three_trailing_bytes_are_accepted_like_rosbags():
    raw = GOOD + b'\0\0\0'
    STORE.deserialize_cdr(raw, IMU_TYPE)
    assert imu_sample(raw) == imu_sample(GOOD)
    assert decode_many([raw]).t_ns.tolist() == [imu_sample(GOOD)[0]]


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_vectorized_and_scalar_decoders_agree_on_any_bytes(data):
    """Random damage to good messages: decode_many keeps exactly what decode accepts."""
    base = encode(ImuMessage(10 ** 18, data.draw(st.sampled_from(FRAMES)),
                             linear_acceleration=(1.5, -2.5, 9.8)),
                  little_endian=data.draw(st.booleans()))
    raws = []
    for _ in range(data.draw(st.integers(1, 4))):
        raw = bytearray(base)
        for _ in range(data.draw(st.integers(0, 3))):
            pos = data.draw(st.integers(0, len(raw) - 1))
            raw[pos] = data.draw(st.integers(0, 255))
        cut = data.draw(st.integers(0, len(raw) + 4))
        raws.append(bytes(raw[:cut]) if cut <= len(raw) else bytes(raw) + b'\0' * (cut - len(raw)))
    expect = []
    for raw in raws:
        try:
            expect.append(imu_sample(raw))
        except ImuCodecError:
            expect.append(None)
    batch = decode_many(raws, strict=False)
    assert batch.bad.tolist() == [i for i, e in enumerate(expect) if e is None]
    good = [e for e in expect if e is not None]
    assert batch.t_ns.tolist() == [e[0] for e in good]
    np.testing.assert_array_equal(batch.acc.reshape(-1, 3), np.array([e[1:] for e in good],
                                                                     float).reshape(-1, 3))


@pytest.mark.parametrize('little', [True, False])
@pytest.mark.parametrize('frame', ['', 'head_imu', 'a' * 13, 'tête_ß'])
def test_template_pack_equals_encode_and_rosbags(frame, little):
    rng = np.random.default_rng(len(frame) + 10 * little)
    base = _random_msg(rng, frame)
    tpl = ImuTemplate(base, little_endian=little)
    stamps = [0, -1, 10 ** 9 - 1, -2 ** 31 * 10 ** 9, (2 ** 31 - 1) * 10 ** 9 + 999_999_999,
              int(rng.integers(0, 2 ** 60))]
    accs = [tuple(rng.standard_normal(3) * 10) for _ in stamps]
    got = tpl.pack_many(stamps, accs)
    for t, a, raw in zip(stamps, accs, got):
        m = dataclasses.replace(base, t_ns=t, linear_acceleration=a)
        assert raw == encode(m, little_endian=little)
        assert raw == bytes(STORE.serialize_cdr(_rosbags(m), IMU_TYPE, little_endian=little))
        assert decode(raw) == m
    # The template is not changed by packing: the base comes out again.
    assert tpl.pack(base.t_ns, *base.linear_acceleration) == encode(base, little_endian=little)


def test_template_refuses_a_stamp_outside_int32_seconds():
    tpl = ImuTemplate(ImuMessage(0, 'imu'))
    for t in (2 ** 31 * 10 ** 9, -2 ** 31 * 10 ** 9 - 1):
        with pytest.raises(ImuCodecError, match='int32'):
            tpl.pack(t, 0.0, 0.0, 0.0)
