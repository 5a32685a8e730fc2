# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
# Parameters of the diagnosis node (wbv_ros/nodes/diagnosis.py; README "Diagnosis node").
/**:
  ros__parameters:
    model: supine_planar_rigid    # the model the prediction node runs (catalog name or file)
    mass_kg: 0.0                  # 0 = the model's default subject
    height_m: 0.0
    posture: ''
    input_prefix: transmissibility  # relative: <namespace>/transmissibility/{h1,...,summary}
    output_topic: diagnosis
    band_hz: [0.5, 20.0]
    alpha: 0.01                   # family-wise error rate of the band scan
    min_averages: 20.0
    min_coherence: 0.3
    nperseg: 512
    window: hann
    diagnostics_period_s: 1.0
