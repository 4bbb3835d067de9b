# hri_perception node parameters: --ros-args --params-file <this file>
hri_perception:
  ros__parameters:
    detector: groundtruth      # simulation: relay the sim_human node's ground truth
    image_width: 320
    image_height: 240
    use_sim_time: true
