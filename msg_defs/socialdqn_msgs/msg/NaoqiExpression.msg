# naoqi backend -> hri_perception: the robot's own expression estimate (ALFaceCharacteristics).
std_msgs/Header header           # stamp: when NAOqi was read
int32 person_id                  # NAOqi's id of the person
float32[] properties             # ExpressionProperties, 5 values 0..1: neutral, happy, surprised, angry, sad
