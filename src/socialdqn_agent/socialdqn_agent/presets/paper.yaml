# The reference run of the SocialDQN paper (results/20220209_201938/hyperparams.py, run 20220214_052339),
# with the fixes of docs/reference-implementation.md §5: target copied at start, BatchNorm synced, truncation bootstraps.
preset: paper
seed: 0
episodes: 15000
social: true          # false = the "without social signals" ablation (image-only network)
device: auto          # auto | cpu | cuda
env:                  # sim_human.config.SimConfig fields
  max_steps: 25
  num_emotion_classes: 4
  room_scale: 0.5            # the calibrated 10 x 6 m hall (docs/simulator.md); 1.0: runs before 2026-12-16
  idle_action_rule: reacted  # robot_last: the perceived-action rule before 2026-12-16
rewards:              # paper Table 1
  hs_success: 1.0
  hs_fail: -0.2
  eg_success: 0.0
  eg_fail: -0.1
  neutral: 0.0
  ep_fail: -1.0
learner:
  optimizer: adam
  lr: 2.5e-4
  gamma: 0.99
  batch_size: 64
  loss: mse
  double_dqn: false
  grad_clip: null
  target_update: soft
  tau: 1.0e-3
  target_update_every: 1
  augment: none          # none | shift: DrQ's random shift of s and s' in gradient updates
  augment_pad: 9         # largest shift in pixels (DrQ's 4 of 84 scaled to 198)
  precision: fp32        # fp32 | bf16: the update's passes under autocast (weights, Adam, loss, acting in fp32)
replay:
  capacity: 50000
  min_size: 300       # replay_initial: learning starts once the buffer holds more
  storage: lz4        # lz4 | ram | memmap
updates:
  every: episode      # episode | step
  interval: 1         # episodes (or steps) between learning phases
  count: 1            # gradient steps per learning phase
exploration:
  kind: exponential_per_episode   # or linear_per_step
  start: 1.0
  end: 0.05
  decay: 0.999        # per episode (exponential) / number of steps to reach `end` (linear)
checkpoint_every: 250 # episodes
evaluation:
  runs: 5
  steps: 500
offline:                 # socialdqn train-offline: updates on the recorded transitions
  updates: 10000
  log_every: 100
  checkpoint_every: 1000
distill:                 # socialdqn distill: a student learns a teacher's Q-values in another camera style
  steps: 10000           # student-driven steps, each state labelled by the teacher (DAgger's data)
  update_every: 2        # one update every 2 steps: 4,751 in 10,000 steps (as fast)
  lr: 1.0e-4
  epsilon: 0.1
  capacity: 8000         # labelled states in RAM, about 2.5 GB of frames
  min_size: 500
  log_every: 1000
  ema: null              # the saved student: null = its last weights, or an average of them (decay per update)
