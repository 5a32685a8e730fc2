# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The player's loop arithmetic: header-stamp patching in CDR bytes, the pass shift."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores

from wbv_ros.nodes.player import loop_shift_ns, shift_header_stamp

STORE = get_typestore(Stores.ROS2_JAZZY)


def _imu(sec: int, nsec: int, frame: str = 'head_imu') -> object:
    m = STORE.types
    Imu, Header, Time = (m['sensor_msgs/msg/Imu'], m['std_msgs/msg/Header'],
                         m['builtin_interfaces/msg/Time'])
    Q, V = m['geometry_msgs/msg/Quaternion'], m['geometry_msgs/msg/Vector3']
    cov = np.zeros(9)
    return Imu(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame),
               orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=cov,
               angular_velocity=V(x=0.1, y=0.2, z=0.3), angular_velocity_covariance=cov,
               linear_acceleration=V(x=1.0, y=2.0, z=9.81), linear_acceleration_covariance=cov)


@pytest.mark.parametrize('little', [True, False])
@pytest.mark.parametrize('sec, nsec, shift', [(1_700_000_000, 999_999_999, 1),
                                              (5, 250_000_000, 10_000_000_000),
                                              (0, 0, 2_500_000_001)])
def test_shifted_stamp_equals_the_serializer_output_of_the_shifted_message(
        little: bool, sec: int, nsec: int, shift: int) -> None:
    # Truth: rosbags' own serializer of the message with the shifted stamp.
    order = 'little' if little else 'big'
    raw = bytes(STORE.serialize_cdr(_imu(sec, nsec), 'sensor_msgs/msg/Imu',
                                    little_endian=little))
    s2, n2 = divmod(sec * 1_000_000_000 + nsec + shift, 1_000_000_000)
    want = bytes(STORE.serialize_cdr(_imu(s2, n2), 'sensor_msgs/msg/Imu',
                                     little_endian=little))
    got = shift_header_stamp(raw, shift)
    assert got == want, order
    back = STORE.deserialize_cdr(got, 'sensor_msgs/msg/Imu')
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (s2, n2)
    assert back.linear_acceleration.z == 9.81 and back.header.frame_id == 'head_imu'


def test_a_stamp_that_would_overflow_or_a_short_message_is_left_alone() -> None:
    raw = bytes(STORE.serialize_cdr(_imu(2**31 - 1, 0), 'sensor_msgs/msg/Imu'))
    assert shift_header_stamp(raw, 10**9) == raw
    assert shift_header_stamp(b'\x00\x01\x00\x00\x01', 10**9) == b'\x00\x01\x00\x00\x01'
    assert shift_header_stamp(raw, 0) is raw


def test_the_pass_shift_is_the_span_plus_the_fastest_topics_interval() -> None:
    # platform 200 Hz over 10 s, head 250 Hz starting 2 ms later.
    spans = {'/p': (0, 9_995_000_000, 2000), '/h': (2_000_000, 9_998_000_000, 2500)}
    step_h = (9_998_000_000 - 2_000_000) // 2499
    assert loop_shift_ns(spans) == 9_998_000_000 + step_h
    assert loop_shift_ns({'/p': (5, 5, 1)}) == 1_000_000
    assert loop_shift_ns({}) == 1_000_000
