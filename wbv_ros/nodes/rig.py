# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Simulated rig node: publishes platform and body IMU streams of a known linear system."""

from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu

from wbv_ros.core.rig import RigConfig, SimulatedRig
from wbv_ros.nodes.messages import imu_msg
from wbv_ros.core.params import Param
from wbv_ros.nodes.params import declare, values
from wbv_ros.nodes.transmissibility import spin_node

RIG_PARAMS = (
    Param('segments', ['head', 'sternum', 'pelvis'], 'Body IMUs to simulate'),
    Param('seed', 0, 'Random seed of excitation and noise', 0, 2 ** 31 - 1),
    Param('rms_mps2', [0.5, 0.5, 1.0], 'Platform acceleration r.m.s. x, y, z [m/s^2]'),
    Param('step_s', 0.02, 'Publishing period: samples of this much time go out at once [s]',
          0.001, 1.0),
    Param('speed', 1.0, 'Rig time per wall-clock time (stamps run ahead when > 1)', 0.01,
          100.0),
    Param('platform_topic', '/wbv/platform/imu', 'Platform IMU topic', read_only=True),
    Param('body_topic', '/wbv/body/{segment}/imu', 'Body IMU topic pattern', read_only=True),
)


class SimulatedRigNode(Node):
    """Publishes the simulated rig in real time, stamped with this node's clock."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_simulated_rig', **kwargs)
        declare(self, RIG_PARAMS)
        v = values(self, RIG_PARAMS)
        self.rig_config = RigConfig(segments=tuple(v['segments']), seed=int(v['seed']),
                                    rms_mps2=tuple(float(x) for x in v['rms_mps2']))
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
        self._timer = self.create_timer(self._step, self._tick)

    def _tick(self) -> None:
        # Catch up with the clock: the rig time follows wall (or sim) time.
        elapsed = (self.get_clock().now().nanoseconds - self._t0) * self._speed
        while self.rig.time_s * 1e9 < elapsed:
            for name, chunk in self.rig.step(self._step).items():
                pub = self._pubs[name]
                frame = f'{name}_imu'
                for t, a in zip(chunk.t_ns.tolist(), chunk.acc.tolist()):
                    pub.publish(imu_msg(t, a, frame))
                self.published += chunk.t_ns.size


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros simulated_rig_node``."""
    sys.exit(spin_node(SimulatedRigNode, args, 'wbv_ros simulated rig'))


if __name__ == '__main__':
    main()
