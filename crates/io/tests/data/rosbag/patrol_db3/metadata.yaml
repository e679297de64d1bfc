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
    path: patrol_db3.db3
    starting_time:
      nanoseconds_since_epoch: 1766029270040000000
  message_count: 65
  relative_file_paths:
  - patrol_db3.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1766029270040000000
  storage_identifier: sqlite3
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
      name: /people
      offered_qos_profiles: ''
      serialization_format: cdr
      type: people_msgs/msg/People
      type_description_hash: 
        RIHS01_9ea98a5e58f833a9532957bca23a6b8006a12885d5a16c8ca41dd901d10c33b6
  version: 8
