# sim_human -> hri_perception, one per camera image: what a perfect detector would see in it.
std_msgs/Header header           # stamp: the camera image's
string face                      # the face's Ekman label as the simulator shows it, or no_face
bool mutual_gaze                 # an engaged human and a robot focused on it
bool engaged
string human_id
string group                     # the human's emotion group: for analysis only, perception must not use it
float32 distance_m               # human to robot, metres (0 = unknown)
string camera_style              # the simulator's image style that drew the image ("" = not sent)
string face_labels               # the simulator's rule for `face`: distance or recall ("" = not sent)
