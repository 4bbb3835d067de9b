# The ids currently tracked (faces, bodies, persons...), e.g. on /humans/faces/tracked.
std_msgs/Header header
string[] ids
