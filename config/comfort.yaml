# Parameters of the comfort node (wbv_ros/core/params.py COMFORT_PARAMS has every name, range and
# description):  ros2 run wbv_ros comfort_node --ros-args --params-file config/comfort.yaml
/**:
  ros__parameters:
    segments: [head, sternum, pelvis]
    predicted: true                 # also meter /wbv/predicted/<segment>/imu when it appears
    posture: seated                 # seated | standing | recumbent (ISO 2631-1 presets)
    location: ''                    # '' = the posture's default (seated: seat)
    fs_hz: 0.0                      # 0 = measured from the header stamps
    running:
      method: linear                # linear | exponential running r.m.s. (MTVV)
      tau_s: 1.0
    exposure:
      daily_duration_s: 0.0         # 0 = project the exposure measured so far
      reference_s: 28800.0          # A(8): T0 = 8 h
    thresholds:
      comfort_warn_mps2: 0.8        # Annex C: "uncomfortable" from 0.8 m/s2
      comfort_error_mps2: 2.0       # Annex C: "extremely uncomfortable" above 2 m/s2
    publish_period_s: 0.2
    diagnostics_period_s: 1.0
