# sim_human node parameters: ros2 run sim_human sim_human --ros-args --params-file <this file>
sim_human:
  ros__parameters:
    rate: 1.0                  # simulated seconds per wall second; e.g. 20.0 to collect data fast
    camera_rate_hz: 10.0       # naoqi_driver2 publishes the top camera at 10 fps
    encoding: mono8            # or rgb8, as the real naoqi_driver2 publishes
    camera_reliability: reliable
    seed: 0
    emotion_override: ""       # "", neutral, positive or negative
    alternate_neutral_hsclose: false
    resolution: qvga           # 320x240; vga: 640x480, the robot's perception mode (docs/simulator.md)
    camera_style: randomized   # as make run trains; flat, or heldout (a robot-like domain for recording bags)
    room_scale: 0.5            # the calibrated 10 x 6 m hall; 1.0 with idle_action_rule robot_last: the old world
    idle_action_rule: reacted
    robot_placement: fixed     # or random: the robot stands elsewhere each episode
    face_labels: distance      # or recall: faces labelled as the robot's detector finds them (docs/robot.md)
