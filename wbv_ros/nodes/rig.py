# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Simulated rig node: publishes platform and body IMU streams of a known linear system.

The body is the rig's seated chain (``model`` = '') or any catalog model / model file, with
the same subject options as the prediction node.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, cast

from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu

from wbv_ros.core.errors import ConfigError, ModelError
from wbv_ros.core.imu import ImuSeries
from wbv_ros.core.params import RIG_PARAMS
from wbv_ros.core.predict import parse_overrides, prediction_system, RIG_MODEL
from wbv_ros.core.rig import model_segments, RigConfig, SimulatedRig
from wbv_ros.nodes.messages import imu_msg
from wbv_ros.nodes.runtime import declare, node_kwargs, spin_node, validating_callback, values

__all__ = ['RIG_PARAMS', 'SimulatedRigNode', 'main', 'rig_config_from_params']

MAX_STEPS_PER_TICK = 15


class SimulatedRigNode(Node):
    """
    Publishes the simulated rig in real time, stamped with this node's clock.

    With ``use_sim_time`` the rig follows ``/clock`` (stamps and pace), from the first one.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_simulated_rig', **node_kwargs(kwargs))
        declare(self, RIG_PARAMS)
        v = values(self, RIG_PARAMS)
        self.rig_config = rig_config_from_params(v)  # ConfigError: refuse
        self.add_on_set_parameters_callback(
            validating_callback(self, RIG_PARAMS, rig_config_from_params))
        self.rig = SimulatedRig(self.rig_config,
                                start_ns=self.get_clock().now().nanoseconds)
        qos = QoSProfile(depth=200)
        self._pubs = {}
        for name in self.rig.names:
            topic = v['platform_topic'] if name == 'platform' else \
                v['body_topic'].replace('{segment}', name)
            self._pubs[name] = self.create_publisher(Imu, topic, qos)
        self._step = float(v['step_s'])
        self._speed = float(v['speed'])
        self._t0 = self.get_clock().now().nanoseconds
        self.published = 0
        # In-process observers of every chunk published: callables (stream name, ImuSeries).
        self.taps: list[Callable[[str, ImuSeries], None]] = []
        self._timer = self.create_timer(self._step, self._tick)

    def _tick(self) -> None:
        # Catch up with the clock: the rig time follows wall (or sim) time. A tick publishes
        # at most MAX_STEPS_PER_TICK steps: when the process cannot keep up, the rig falls
        # behind (stamps are rig time) instead of sending bursts that overflow the queues.
        now = self.get_clock().now().nanoseconds
        if self._t0 == 0:
            # use_sim_time before the first /clock: the clock reads 0. Start the rig at the
            # first sim time instead of catching up from 1970.
            if now == 0:
                return
            self.rig = SimulatedRig(self.rig_config, start_ns=now)
            self._t0 = now
        elapsed = (now - self._t0) * self._speed
        steps = 0
        while self.rig.time_s * 1e9 < elapsed and steps < MAX_STEPS_PER_TICK:
            steps += 1
            for name, chunk in self.rig.step(self._step).items():
                pub = self._pubs[name]
                # One message object per stream, refilled: publish() serializes it at once.
                msg = imu_msg(0, (0.0, 0.0, 0.0), f'{name}_imu')
                st, la = msg.header.stamp, msg.linear_acceleration
                for t, (x, y, z) in zip(chunk.t_ns.tolist(), chunk.acc.tolist()):
                    st.sec, st.nanosec = t // 1_000_000_000, t % 1_000_000_000
                    la.x, la.y, la.z = x, y, z
                    pub.publish(msg)
                self.published += chunk.t_ns.size
                for tap in self.taps:
                    tap(name, chunk)


def rig_config_from_params(v: dict[str, Any]) -> RigConfig:
    """
    Build the rig configuration of the node's parameter values.

    Raises
    ------
    ConfigError
        Unknown or unstable model, no listed segment in the model, bad values.
    """
    model = None
    if v['segments'] is None:  # 'segments:=[]': rcl cannot type an empty list
        raise ConfigError('segments=[] must name at least one body IMU')
    segments = tuple(v['segments'])
    if v['model'] not in ('', RIG_MODEL):
        try:
            model = prediction_system(str(v['model']), float(v['mass_kg']) or None,
                                      float(v['height_m']) or None, str(v['posture']) or None,
                                      parse_overrides(str(v['set'])))
        except ModelError as err:
            raise ConfigError(f"model {v['model']!r}: {err}") from err
        have = model_segments(model)
        segments = tuple(s for s in segments if s in have)
        if not segments:
            raise ConfigError(f"model {v['model']!r} has segments {list(have)}, none of "
                              f"segments={list(v['segments'])}")
    # x, y, z [m/s^2] (typed as RigConfig's three; the count is not checked here)
    rms = cast('tuple[float, float, float]', tuple(float(x) for x in v['rms_mps2']))
    return RigConfig(segments=segments, seed=int(v['seed']), rms_mps2=rms, model=model)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros simulated_rig_node``."""
    sys.exit(spin_node(SimulatedRigNode, args, 'wbv_ros simulated rig'))


if __name__ == '__main__':
    main()
