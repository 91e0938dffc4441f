# mcap_replay (usv_logging): plays a recorded bag (or one .mcap file) back onto its topics, with
# /clock from the log time, for nodes run with use_sim_time. Equal to the node's defaults.
#   mcap_replay --ros-args --params-file config/mcap_replay.yaml -p bag:=runs/RUN/bag
mcap_replay:
  ros__parameters:
    bag: ""                     # required: an .mcap file or a rosbag2 bag directory
    rate: 1.0                   # playback speed factor (2 = twice as fast)
    start_offset: 0.0           # s of log time skipped at the start
    topics: []                  # topics to play; [] = every recorded topic
    remap: []                   # 'from:=to' renames of recorded topic names
    loop: false                 # play again from the start when done
    clock: true                 # publish /clock from the log time
    clock_rate_hz: 100.0        # /clock ticks per wall second
    delay: 0.5                  # wall s before playing (lets subscribers connect)
    wait_for_subscribers: 0     # before the delay, wait until this many played topics have a subscriber
    wait_timeout: 30.0          # longest wait for those subscribers, s (then play anyway)
    progress_period: 1.0        # wall s between progress logs
    queue_depth: 100            # publisher history depth
    exit_when_done: true        # end the node after playing
