# Parameters of the transmissibility node (wbv_ros/core/params.py has every name, its range
# and description). Use with:
#   ros2 run wbv_ros transmissibility_node --ros-args --params-file config/transmissibility.yaml
# and `wbv-ros analyze BAG --params-file config/transmissibility.yaml` for identical settings
# offline.
/**:
  ros__parameters:
    segments: [head, sternum, pelvis]
    fs_hz: 200.0
    input_axes: ['x', 'y', 'z']  # quoted: YAML 1.1 reads a bare y as a boolean
    output_axes: ['x', 'y', 'z']
    band_hz: [0.5, 20.0]
    publish_period_s: 0.5
    diagnostics_period_s: 1.0
    welch:
      nperseg: 1024
      overlap: 0.5
      window: hann
      detrend: constant
      averaging: cumulative
    align:
      max_bridge_s: 0.05
      gap_factor: 2.5
      saturation_mps2: 156.9
      rate_tolerance: 0.2
    plot:  # Foxglove / PlotJuggler topics <prefix>/spectrum/... and <prefix>/bins/...
      enabled: true
      bins: 100
      band_hz: [0.5, 30.0]
    # Sensor orientation in the ISO 2631-1 axes (README "Sensor mounting"), e.g.
    # "head=0,90,0; platform=180,0,0" (roll,pitch,yaw deg) or "head=quat:x,y,z,w"; '' = aligned.
    mounting: ''
    gravity:
      window_s: 10.0      # gravity (tilt, gain) estimated over the first 10 s of each IMU
