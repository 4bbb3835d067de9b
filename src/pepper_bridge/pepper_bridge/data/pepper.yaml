# Pepper's joint limits and the four actions' keyframes, as the reference ran them on NAOqi 2.5
# (docs/pepper.md §2 and §7: SocialDQN pepperHRI.py, MDQN robot_actions.py).
# Radians; negative HeadPitch = up; the left arm mirrors the right. The bridge clamps every joint
# target to these limits, narrowed further by what the robot's ALMotion.getLimits reports.
joint_limits:
  HeadYaw: [-2.0857, 2.0857]
  HeadPitch: [-0.7069, 0.6370]
  RShoulderPitch: [-2.0857, 2.0857]
  RShoulderRoll: [-1.5621, -0.0087]
  RElbowYaw: [-2.0857, 2.0857]
  RElbowRoll: [0.0087, 1.5621]
  RWristYaw: [-1.8239, 1.8239]
  RHand: [0.02, 0.98]
  LShoulderPitch: [-2.0857, 2.0857]
  LShoulderRoll: [0.0087, 1.5621]
  LElbowYaw: [-2.0857, 2.0857]
  LElbowRoll: [-1.5621, -0.0087]
  LWristYaw: [-1.8239, 1.8239]
  LHand: [0.02, 0.98]

poses:
  head_neutral: {HeadYaw: 0.0, HeadPitch: -0.2618}
  left_arm_rest: {LShoulderPitch: 1.302, LShoulderRoll: 0.195, LElbowRoll: -0.480, LElbowYaw: -0.562,
                  LWristYaw: -0.637, LHand: 0.66}
  right_arm_rest: {RShoulderPitch: 1.302, RShoulderRoll: -0.195, RElbowRoll: 0.480, RElbowYaw: 0.562,
                   RWristYaw: 0.637, RHand: 0.66}

wait:
  # one target drawn uniformly per wait; null = no head motion
  targets:
    - null
    - {HeadYaw: 0.0, HeadPitch: -0.16}
    - {HeadYaw: 0.2, HeadPitch: -0.1}
    - {HeadYaw: -0.4, HeadPitch: -0.1}
    - {HeadYaw: 0.0, HeadPitch: -0.262}
  move_s: 0.7
  neutral_speed: 0.2
  pause_s: 1.0

look:
  duration_s: 1.0
  face_size: 0.1          # ALTracker.registerTarget("Face", face width in m)
  pointing_speed: 0.15    # NAOqi 2.9 head pointing (no ALTracker)
  pointing_period_s: 0.1
  pointing_gain: 0.6      # share of the way from the head's angle now to the face's bearing (its box's offset
                          # from the head's angle when its frame was taken) gone per new box: smooths noisy boxes

wave:
  animation: animations/Stand/Gestures/Hey_1
  # left-arm keyframes: joint -> [[times s], [angles rad]]
  keyframes:
    LElbowRoll: [[1.0, 1.5, 2.0, 2.5], [-1.021, -0.538, -1.021, -0.538]]
    LElbowYaw: [[1.0, 2.5], [-0.665, -0.665]]
    LHand: [[2.5], [0.66]]
    LShoulderPitch: [[1.0, 2.5], [-0.708, -0.708]]
    LShoulderRoll: [[1.0, 2.5], [0.559, 0.559]]
    LWristYaw: [[1.0, 2.5], [-0.019, -0.019]]
  rest_speed: 0.3

handshake:
  offer:   # open the hand and bring the arm forward, together, over 2 s
    RHand: [[2.0], [0.98]]
    RShoulderPitch: [[2.0], [-0.2058]]
  grip: {RHand: 0.5}
  grip_speed: 0.3
  shake:   # on touch: RShoulderPitch around the offer pose, twice, 0.25 s a stroke
    RShoulderPitch: [[0.25, 0.5, 0.75, 1.0], [0.0, -0.2058, 0.0, -0.2058]]
  rest_speed: 0.1
