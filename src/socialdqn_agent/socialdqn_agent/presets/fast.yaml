# The `make run` budget (docs/benchmarks.md). Same network, rewards and world as `paper`; more
# gradient steps per environment step (one per 4 steps), a faster epsilon schedule, Double DQN,
# Huber loss and hard target updates so it learns in 500 episodes. Trained by itself it uses the
# randomized camera style with DrQ shifts, the reinforcement-learning configuration that kept the
# most of its advantage in the held-out style; `make run` trains it in the flat style as a teacher
# and distils it into a randomized student (`distill`, below), which transfers better
# (docs/transfer.md). `paper` keeps the flat renderer.
preset: fast
seed: 0
episodes: 500
social: true
device: auto
env:
  max_steps: 25
  num_emotion_classes: 4
  room_scale: 0.5            # the calibrated 10 x 6 m hall (docs/simulator.md); 1.0: runs before 2026-12-16
  idle_action_rule: reacted  # robot_last: the perceived-action rule before 2026-12-16
  camera_style: randomized   # flat | randomized (heldout is for evaluation only)
rewards:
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
  batch_size: 32
  loss: huber
  double_dqn: true
  grad_clip: 10.0
  target_update: hard
  tau: 1.0
  target_update_every: 250
  augment: shift         # none | shift: DrQ's random shift of s and s' in gradient updates
  augment_pad: 9         # largest shift in pixels (DrQ's 4 of 84 scaled to 198)
  precision: fp32        # fp32 | bf16: the update's passes under autocast (weights, Adam, loss, acting in fp32)
replay:
  capacity: 20000
  min_size: 500
  storage: lz4
updates:
  every: step
  interval: 4
  count: 1
exploration:
  kind: linear_per_step
  start: 1.0
  end: 0.05
  decay: 7000
checkpoint_every: 100
evaluation:
  runs: 5
  steps: 500
offline:                 # socialdqn train-offline: updates on the recorded transitions
  updates: 4000
  log_every: 100
  checkpoint_every: 1000
distill:                 # socialdqn distill: a student learns a teacher's Q-values in another camera style
  steps: 10000           # student-driven steps, each state labelled by the teacher (DAgger's data)
  update_every: 2        # 4,751 updates; 4 (the DQN updates' ratio) until 2026-12-17 transferred worse: held-out
                         # -2.94 [-4.73, -1.24] over nine paired teachers (docs/transfer.md), for 4 min less on the AMD VM
  lr: 1.0e-4
  epsilon: 0.1
  capacity: 8000         # labelled states in RAM, about 2.5 GB of frames
  min_size: 500
  log_every: 1000
  ema: null              # the saved student: null = its last weights, or an average of them (decay per update)
