rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 9997796223
  files:
  - duration:
      nanoseconds: 9997796223
    message_count: 4376
    path: rig_head_faults_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000300878
  message_count: 4376
  relative_file_paths:
  - rig_head_faults_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000000300878
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 2000
    topic_metadata:
      name: /wbv/platform/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 2376
    topic_metadata:
      name: /wbv/body/head/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
