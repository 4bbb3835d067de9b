# socialdqn_recorder node parameters: --ros-args --params-file <this file>
socialdqn_recorder:
  ros__parameters:
    output_dir: bags
    bag_name: ""               # "" = socialdqn_<date>_<time>
    compression: zstd          # MCAP chunk compression; none is faster and larger
    flush_every_s: 1.0         # a SIGKILL loses at most this much
    drop_report_s: 10.0        # wall s between warnings about camera frames never received (gaps in stamps)
    use_sim_time: false        # bag time = receive time on the system clock (as ros2 bag record)
