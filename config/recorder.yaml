# Defaults of recorder_node (node name recorder):
#   recorder_node --ros-args --params-file config/recorder.yaml -p output:=runs/mine
# Generated from the declarations (`phri params --write`); see docs/recording.md.
recorder:
  ros__parameters:
    # bag directory ('' = runs/rec_<YYYYmmdd_HHMMSS>); must not exist or be empty [read-only (fixed at start)]
    output: ''
    # topics to record, absolute or relative to the recorder's namespace and remapped as any name of it ([] = every topic discovered, graph polled every poll_period s) [read-only (fixed at start)]
    topics: []
    # chunk compression [one of zstd, lz4, none; read-only (fixed at start)]
    compression: zstd
    # chunk size before compression, bytes [>= 1; read-only (fixed at start)]
    chunk_size: 1048576
    # a chunk is written at least this often: the most a crash can lose, s [> 0; read-only (fixed at start)]
    max_chunk_interval: 1.0
    # subscription queue depth per topic, messages [>= 1; read-only (fixed at start)]
    queue_depth: 1000
    # period of the graph poll for new topics, s [> 0; read-only (fixed at start)]
    poll_period: 0.5
    # free disk space needed to start, MB [>= 0; read-only (fixed at start)]
    min_free_mb: 100.0
    # write /tf and /tf_static computed from the recorded /joint_states and /robot_description (and not the graph's own /tf, /tf_static) [read-only (fixed at start)]
    derive_tf: true
    # derived /tf: one message per this much joint-state time (0 = every state), s [>= 0; read-only (fixed at start)]
    tf_period: 0.005
    # rclpy executor of the recording loop [one of events, single; read-only (fixed at start)]
    executor: events
