rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 7998179645
  files:
  - duration:
      nanoseconds: 7998179645
    message_count: 6400
    path: rig_trunk_sqlite3.db3
    starting_time:
      nanoseconds_since_epoch: 1700000000000309894
  message_count: 6400
  relative_file_paths:
  - rig_trunk_sqlite3.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000000309894
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 1600
    topic_metadata:
      name: /wbv/platform/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 1600
    topic_metadata:
      name: /wbv/body/sternum/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 3200
    topic_metadata:
      name: /wbv/body/pelvis/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
