# socialdqn_agent node parameters: --ros-args --params-file <this file> -p checkpoint:=runs/latest
socialdqn_agent:
  ros__parameters:
    checkpoint: ""             # checkpoint file or run folder; "" acts with an untrained network
    preset: fast               # config used when there is no checkpoint
    epsilon: 0.0               # greedy; for data collection e.g. epsilon 1.0, epsilon_end 0.05
    epsilon_end: -1.0          # -1: keep epsilon constant
    epsilon_decay_steps: 0
    frame_interval_s: 0.0      # 0: the checkpoint's spacing (SimDRLSR: 8 frames 1 s apart after each action)
    stale_timeout_s: 3.0       # wall s without input: publish wait and warn instead of acting
    action_timeout_s: 20.0     # wall s for an action to finish before a new episode starts
    reset_timeout_s: 5.0
    max_steps: 0               # 0: the checkpoint's env.max_steps (25)
    seed: 0
    device: auto
    torch_threads: 1           # a single inference thread leaves cores to the other nodes
    image_width: 320
    image_height: 240
    camera_reliability: best_effort
    drop_report_s: 10.0        # wall s between warnings about camera frames never received (gaps in stamps)
    use_sim_time: true         # false on the robot
