# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
# Parameters of the simulated rig (wbv_ros/nodes/rig.py RIG_PARAMS; README "Simulated rig").
/**:
  ros__parameters:
    segments: [head, sternum, pelvis]
    model: ''                     # '' = the rig's seated chain; or a catalog name / model file
    seed: 0
    rms_mps2: [0.5, 0.5, 1.0]     # platform acceleration r.m.s. x, y, z [m/s^2]
    step_s: 0.02
    speed: 1.0
