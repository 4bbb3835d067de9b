# hri_perception on Pepper: --ros-args --params-file src/hri_perception/config/hri_perception_robot.yaml
# Signals come from the camera image alone: the top camera's 640x480 mode (naoqi_camera's default
# resolution: vga in pepper_bridge_robot.yaml) at 10 fps. With naoqi_driver2's stock 320x240 add
# -p image_width:=320 -p image_height:=240 (faces then end about half as far away: docs/robot.md).
# bench/face_recall.py reads this file; see hri_perception.yaml for what each parameter does.
hri_perception:
  ros__parameters:
    detector: haar_fer
    use_sim_time: false
    image_width: 640
    image_height: 480
    drop_report_s: 10.0        # wall s between warnings about camera frames never received (gaps in stamps)
    expression_source: fer     # naoqi: ALFaceCharacteristics through pepper_bridge (backend naoqi)
    gaze_source: frontal       # naoqi: ALGazeAnalysis through pepper_bridge (backend naoqi)
    naoqi_max_age_s: 1.0
    haar_scale_factor: 1.2
    haar_min_neighbors: 3          # 5 finds hardly any head under 40 px at 320x240 (bench/face_recall.py)
    haar_min_size: 24              # the frontal cascade's own window: no smaller face can be found
    track_min_iou: 0.3
    track_max_missing: 3
    fer_model_path: ''
    cv_threads: 2                  # 640x480 costs about 4x 320x240: one core is not enough at 10 fps here (docs/benchmarks.md)
    camera_rate_hz: 10.0
    stats_period_s: 10.0
