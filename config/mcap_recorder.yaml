# mcap_recorder (usv_logging): documented defaults, equal to the node's (RecorderConfig).
#   ros2 run usv_logging mcap_recorder --ros-args --params-file config/mcap_recorder.yaml \
#       -p output:=runs/lake_2026_06_01
# The bag is a rosbag2 directory (NAME/NAME_0.mcap, ..., metadata.yaml), readable by
# `ros2 bag info/play`, Foxglove, rosbags and the mcap tools. Units: bytes, seconds.
mcap_recorder:
  ros__parameters:
    output: ""                  # bag directory to create (must not exist); "" = rosbag2_<UTC time>
    # topics: default = every topic of the stack (usv_common.topics.ALL, the one list of them);
    #   give a list to record fewer, e.g. [imu/data, gps/fix]. Relative names resolve in the
    #   node's namespace (one boat per namespace).
    all_topics: false           # true: every topic that appears (except /rosout, /parameter_events)
    compression: zstd           # chunk compression: zstd | lz4 | none
    chunk_size: 1048576         # bytes (uncompressed) before a chunk is written
    flush_interval: 0.4         # s: an open chunk older than this is written; a crash (SIGKILL,
                                #   power cut) loses at most this + the 0.1 s flush timer (0.5 s)
    fsync: true                 # fsync each written chunk (survives a power cut, not only a kill)
    metadata_interval: 2.0      # s: metadata.yaml's message counts refreshed at most this often
                                #   (a new topic or file at once; rosbag2 writes it only at the end)
    max_bag_size: 0             # bytes per file before splitting; 0 = no size split
    max_bag_duration: 0.0       # s of log time per file before splitting; 0 = no time split
    discovery_period: 0.5       # s between polls for new topics (steady clock)
    queue_depth: 1000           # subscription history depth, messages (absorbs bursts)
    drain_batch: 100            # messages taken from a topic's queue per callback (1 = executor only)
