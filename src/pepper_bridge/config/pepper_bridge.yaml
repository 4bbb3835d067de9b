# pepper_bridge node parameters: --ros-args --params-file <this file>
pepper_bridge:
  ros__parameters:
    backend: sim               # sim drives the sim_human node; naoqi (robot issue) drives Pepper
    action_timeout_s: 20.0     # wall seconds before a command the backend never finished is aborted
    use_sim_time: true         # false on the robot
