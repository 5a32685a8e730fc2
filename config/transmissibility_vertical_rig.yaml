# A vertical-only rig (single-axis shaker): one input axis, z outputs, and the IMU topics made
# reliable (a bag player or a wired driver that must not lose samples): the platform and every
# body segment listed below. QoS overrides are keyed by the fully qualified topic name, so they
# name the default /wbv namespace; a graph moved with -r __ns:=/rig2 needs /rig2/... keys.
/**:
  ros__parameters:
    segments: [head, sternum, pelvis]
    fs_hz: 250.0
    input_axes: ['z']
    output_axes: ['z']
    welch:
      nperseg: 1024
      overlap: 0.5
      averaging: sliding
      n_sliding: 30
    qos_overrides:
      /wbv/platform/imu:
        subscription:
          reliability: reliable
          depth: 1000
      /wbv/body/head/imu:
        subscription:
          reliability: reliable
          depth: 1000
      /wbv/body/sternum/imu:
        subscription:
          reliability: reliable
          depth: 1000
      /wbv/body/pelvis/imu:
        subscription:
          reliability: reliable
          depth: 1000
