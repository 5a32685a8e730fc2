# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Real-DDS test of the comfort node's weighted transmissibility at its reduced cost (issue 14).

The node feeds its spectral pipelines only when a Welch segment can be due and re-estimates
the weighted transmissibility only when a segment was averaged; the value it publishes must
still be the offline one (every sample pushed at once into a pipeline and its input spectrum)
for a stream with a break in it, and it must not re-estimate more often than the spectra change.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np
import pytest

from conftest import claim_domains

DOMAIN = claim_domains()

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.core.pipeline import TransmissibilityPipeline  # noqa: E402
from wbv_ros.core.seat import InputSpectrum, weighted_transmissibilities  # noqa: E402
from wbv_ros.nodes.comfort import ComfortNode  # noqa: E402
from wbv_ros.nodes.messages import imu_msg  # noqa: E402

pytestmark = pytest.mark.dds

FS = 400.0
T0_NS = 1_700_000_000 * 1_000_000_000
G = np.array([0.0, 0.0, 9.81])


def _streams() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """8 s at 400 Hz; the head IMU is silent for 0.3 s at 4 s (a break of its pipeline)."""
    rng = np.random.default_rng(11)
    n = int(8.0 * FS)
    t = T0_NS + np.round(np.arange(n) * 1e9 / FS).astype(np.int64)
    x = 0.4 * rng.standard_normal((n, 3))
    y = 1.7 * x + 0.05 * rng.standard_normal((n, 3))
    hole = (t >= T0_NS + 4_000_000_000) & (t < T0_NS + 4_300_000_000)
    return {'platform': (t, x + G), 'head': (t[~hole] + 90_000, y[~hole] + G)}


def test_weighted_transmissibility_equals_offline_through_a_break() -> None:
    rclpy.init(domain_id=DOMAIN)
    node = ComfortNode(parameter_overrides=[
        Parameter('segments', value=['head']), Parameter('predicted', value=False),
        Parameter('publish_period_s', value=0.05), Parameter('exposure.persist', value=False),
        Parameter('transmissibility.nperseg', value=256),
        Parameter('float_topics', value=['aw_z'])])
    peer = rclpy.create_node('wbv_comfort_weighted_test')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(peer)

    def wait_for(cond: Callable[[], bool], timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            ex.spin_once(timeout_sec=0.02)
        return cond()
    try:
        pubs = {'platform': peer.create_publisher(Imu, '/wbv/platform/imu', QoSProfile(depth=500)),
                'head': peer.create_publisher(Imu, '/wbv/body/head/imu', QoSProfile(depth=500))}
        got: list[DiagnosticArray] = []
        peer.create_subscription(DiagnosticArray, '/wbv/comfort', got.append, 50)
        assert wait_for(lambda: all(p.get_subscription_count() for p in pubs.values()))
        loc = node.locations['head']
        estimates = []
        estimate = loc.pipeline.estimate

        def counted() -> Any:
            estimates.append(loc.pipeline.version)
            return estimate()
        loc.pipeline.estimate = counted  # type: ignore[method-assign]

        def received(name: str) -> int:
            lc = node.locations[name]
            return lc.meter.counters.received + len(lc.buf)
        s = _streams()
        for a in range(0, s['platform'][0].size, 50):  # in batches, as a live graph sends
            goal = {}
            for name, (t, acc) in s.items():
                for k in range(a, min(a + 50, t.size)):
                    pubs[name].publish(imu_msg(int(t[k]), acc[k]))
                goal[name] = received(name) + len(t[a:a + 50])
            assert wait_for(lambda: all(received(n) >= g for n, g in goal.items()))
        n0 = len(got)
        node.publish_metrics()  # everything drained (and whatever can complete a segment fed)
        assert wait_for(lambda: len(got) > n0 and any(
            st.name == 'head' for st in got[-1].status))
        published = {kv.key: kv.value for st in got[-1].status if st.name == 'head'
                     for kv in st.values}
        pipe = loc.pipeline
        assert pipe.health()['streams']['body']['breaks'] == 1
        # offline: every sample at once into a pipeline of the node's configuration
        ref = TransmissibilityPipeline(node.config.transmissibility)
        ref_spec = InputSpectrum(ref)
        ref.push('platform', *s['platform'])
        ref.push('body', *s['head'])
        ref_spec.sync()
        assert ref.n_segments == pipe.n_segments >= 8  # both sides of the break
        w = dict(zip('xyz', node.config.meter.meter_preset().weightings))
        want = weighted_transmissibilities(ref.estimate(), ref_spec.gxx(), w)
        for a in 'xyz':
            assert float(published[f'weighted_transmissibility_{a}']) == pytest.approx(
                want[f'body.{a}'], rel=1e-12)
            # the gain, within the error of resampling white noise onto the 200 Hz grid
            assert want[f'body.{a}'] == pytest.approx(1.7, rel=0.05)
        # re-estimated once per change of the spectra, not at every publication
        assert len(estimates) == len(set(estimates)) <= pipe.n_segments + 1
        assert node.publications > len(estimates)
    finally:
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
        rclpy.try_shutdown()
