# pepper_bridge on a real Pepper: --ros-args --params-file <this file> -p robot_ip:=<Pepper's address>
# (docs/robot.md). NAOqi 2.9: -p naoqi_version:=2.9 and the password in NAOQI_PASSWORD.
pepper_bridge:
  ros__parameters:
    backend: naoqi
    robot_ip: ""                       # required: Pepper's IP address
    naoqi_version: "2.5"               # 2.5: tcp://IP:9559; 2.9: tcps://IP:9503 with user/password
    naoqi_url: ""                      # explicit endpoint instead (e.g. the desk stand-in's)
    user: nao                          # NAOqi 2.9 only; the password comes from NAOQI_PASSWORD
    look_mode: ""                      # "" = tracker on 2.5 (ALTracker), head_pointing on 2.9
    wave_style: keyframes              # keyframes: the reference's arm motion; animation: stock Hey_1
    greeting: Hello                    # said while waving; "" = silent
    offer_window_s: 5.0                # handshake: how long the open hand is offered (at most 10)
    max_speed: 0.3                     # cap on every setAngles speed fraction
    gaze_source: naoqi                 # wave success: naoqi (ALGazeAnalysis) or perception (gazing topic)
    face_characteristics: false        # publish ALFaceCharacteristics' estimate on /pepper/face_expression
    disable_arm_collision_protection: false   # the reference disabled it; opt in only with the safety checklist
    autonomous_life: disabled          # set while running, restored on exit; "" = leave it alone
    rest_on_exit: true                 # ALMotion.rest() when the bridge stops
    idle_rest_s: 30.0                  # watchdog: rest pose when no action came for this long
    handshake_min_interval_s: 5.0      # reject handshakes closer together than this
    action_timeout_s: 30.0             # wall s before an unfinished command is aborted
    use_sim_time: false

# naoqi_camera (robots without naoqi_driver2), same file:
#   .venv/bin/naoqi_camera --ros-args --params-file src/pepper_bridge/config/pepper_bridge_robot.yaml -p robot_ip:=<IP>
naoqi_camera:
  ros__parameters:
    robot_ip: ""                       # required: Pepper's IP address
    naoqi_version: "2.5"
    user: nao                          # NAOqi 2.9 only; the password comes from NAOQI_PASSWORD
    resolution: vga                    # 640x480 (kVGA), what hri_perception_robot.yaml expects; qvga: 320x240
    encoding: rgb8
    rate_hz: 10.0
    use_sim_time: false
