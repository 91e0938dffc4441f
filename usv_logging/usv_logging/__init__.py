"""rosbag2-compatible mcap logging of lake runs: recorder and replay nodes (executables
``mcap_recorder``, ``mcap_replay``), the bag writer and reader, and recovery of unfinished files
(``mcap_recover``).
"""
