# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
# Parameters of the prediction node (wbv_ros/nodes/prediction.py; README "Prediction node").
/**:
  ros__parameters:
    # Catalog name, 'rig' (the simulated rig's chain) or a model file (config/models/*.yaml).
    model: supine_planar_rigid
    mass_kg: 0.0          # subject body mass [kg]; 0 = the model's default subject
    height_m: 0.0         # stature [m]; 0 = the model's default
    posture: ''           # seated models: neutral | flexion | lateral_flexion | rotation
    set: ''               # overrides, e.g. 'k1=55000, c1=170'
    method: foh           # foh (first-order hold) | zoh
    rate_window: 32       # intervals per rate estimate
    rate_tolerance: 0.05  # relative rate change that re-discretises the model
    gap_factor: 2.5       # interval / period ratio that resets the state
    batch: 1000           # most platform messages per prediction step (a full one goes at once)
    latency_s: 0.005      # longest a sample waits: what has arrived is predicted every 5 ms
    diagnostics_period_s: 1.0
    # Sensor orientation in the ISO 2631-1 axes (README "Sensor mounting"), e.g.
    # "head=0,90,0; platform=180,0,0" (roll,pitch,yaw deg) or "head=quat:x,y,z,w"; '' = aligned.
    mounting: ''
    gravity:
      window_s: 10.0      # gravity (tilt, gain) estimated over the first 10 s of each IMU
    # The dashboard's measured-vs-predicted trace (published only while subscribed).
    trace_rate_hz: 50.0   # block means [Hz]; 0 = off
    trace_period_s: 0.2   # publishing period [s]
    trace_segments: ''    # measured segments traced ('' = every predicted one)
