# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Re-create the sample bags of this folder (see README.md): ``python bags/make_bags.py``."""

from __future__ import annotations

from pathlib import Path
import shutil

import numpy as np

from wbv_ros.core.rig import record, RigConfig
from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag

HERE = Path(__file__).resolve().parent
START_NS = 1_700_000_000 * 10 ** 9


def _bag(name: str, cfg: RigConfig, duration: float, storage: str, faults: bool = False
         ) -> Path:
    rec = record(cfg, duration, start_ns=START_NS)
    topics = default_topics(cfg.segments)
    streams = {}
    for role, ch in rec.items():
        t, acc = ch.t_ns.copy(), ch.acc.copy()
        if faults and role == 'head':
            t0 = t[0]
            drop = (t > t0 + int(4.0e9)) & (t < t0 + int(4.5e9))  # a 0.5 s dropout
            t, acc = t[~drop], acc[~drop]
            acc[100, 0] = np.nan  # a corrupt sample
            acc[900:902, 2] = 156.9  # two clipped samples (16 g range)
            t = np.insert(t, 1500, t[1499])  # a duplicate stamp
            acc = np.insert(acc, 1500, acc[1499], axis=0)
            t[2000], t[2001] = t[2001], t[2000]  # two samples swapped in order
        # Received 0.3 ms after the newest stamp so far: the swapped pair stays swapped.
        recv = np.maximum.accumulate(t) + 300_000
        streams[topics[role]] = ImuSeries(t, acc, f'{role}_imu', recv)
    out = HERE / name
    if out.exists():
        shutil.rmtree(out)
    return write_imu_bag(out, streams, storage=storage)


def main() -> None:
    """Write the three sample bags."""
    body = RigConfig().body
    _bag('rig_head_mcap', RigConfig(seed=1, segments=('head',), body=body[:1]), 10.0, 'mcap')
    _bag('rig_trunk_sqlite3', RigConfig(seed=2, segments=('sternum', 'pelvis'),
                                        body=body[1:3]), 8.0, 'sqlite3')
    _bag('rig_head_faults_mcap', RigConfig(seed=3, segments=('head',), body=body[:1]), 10.0,
         'mcap', faults=True)


if __name__ == '__main__':
    main()
