rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 9800000000
  files:
  - duration:
      nanoseconds: 9800000000
    message_count: 65
    path: patrol_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1766029270040000000
  message_count: 65
  relative_file_paths:
  - patrol_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1766029270040000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /map
      offered_qos_profiles: ''
      serialization_format: cdr
      type: nav_msgs/msg/OccupancyGrid
      type_description_hash: 
        RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7
  - message_count: 20
    topic_metadata:
      name: /amcl_pose
      offered_qos_profiles: ''
      serialization_format: cdr
      type: geometry_msgs/msg/PoseWithCovarianceStamped
      type_description_hash: 
        RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e
  - message_count: 44
    topic_metadata:
      name: /tracked_persons
      offered_qos_profiles: ''
      serialization_format: cdr
      type: spencer_tracking_msgs/msg/TrackedPersons
      type_description_hash: 
        RIHS01_ff1e8664006cb714514f28e537ddf9b82d898b47909897eed6f5c172deb9378b
  version: 8
