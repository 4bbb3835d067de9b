# hri_perception node parameters: --ros-args --params-file <this file>
# On the robot use hri_perception_robot.yaml (detector haar_fer, wall-clock time).
hri_perception:
  ros__parameters:
    detector: groundtruth      # simulation: relay the sim_human node's ground truth; haar_fer: from the image
    image_width: 320
    image_height: 240
    drop_report_s: 10.0        # wall s between warnings about camera frames never received (gaps in stamps)
    use_sim_time: true
    # Only read with detector haar_fer (defaults shown):
    # expression_source: fer   # fer (the fer TFLite model on the face crop) | naoqi (ALFaceCharacteristics
    #                          #   on /pepper/face_expression; fer when none arrived within naoqi_max_age_s)
    # gaze_source: frontal     # frontal (both eyes in a frontal face: a proxy for ALGazeAnalysis) | naoqi
    #                          #   (/pepper/looking_at_robot; not gazing when none arrived within naoqi_max_age_s)
    # naoqi_max_age_s: 1.0     # wall seconds a NAOqi expression or gaze value stays usable
    # haar_scale_factor: 1.2   # Haar pyramid step (> 1); 1.1 finds a few more faces at about twice the cost
    # haar_min_neighbors: 5    # overlapping detections needed to accept a face (the robot file: 3)
    # haar_min_size: 30        # smallest face box in pixels (a head about 48 px high: 1.4 m at 320x240, 2.7 m at
    #                          #   640x480); 24 is the cascade's window, the robot file's value (docs/robot.md)
    # track_min_iou: 0.3       # a face keeps its id while it overlaps its last box this much...
    # track_max_missing: 3     # ...and was missed for at most this many frames
    # fer_model_path: ''       # '' = fer/data/emotion_model_quantized.tflite of the installed fer package
    # cv_threads: 1            # OpenCV threads; 1 leaves the other cores to the agent (0 = OpenCV's default)
    # camera_rate_hz: 10.0     # the camera's rate: a warning is logged when processing is slower
    # stats_period_s: 10.0     # log processing time (mean, p95, max) and achieved fps this often (0 = off)
