# hri_perception -> agent, one per camera image: the face, expression, gaze and engagement in it.
std_msgs/Header header           # stamp: the camera image's
string face_id                   # "" = no face (then expression is "" too)
string expression                # an hri_msgs/Expression constant (neutral, happy, sad, ...)
bool gazing                      # the face looks at the robot
uint8 engagement                 # an hri_msgs/EngagementLevel level: 0 unknown .. 4 disengaging
int32[] roi                      # the face box [x, y, width, height] in image pixels; empty = unknown
float32 confidence               # the detector's confidence in the expression, 0..1 (0 = not estimated)
uint32 image_width               # the image's size in pixels, to turn the box into a bearing (0 = unknown)
uint32 image_height
