# Who looks at whom: sender gazes at receiver; an empty id is the robot itself.
std_msgs/Header header

string sender
string receiver
