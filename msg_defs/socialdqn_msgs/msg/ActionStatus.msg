# The lifecycle of one robot command: started, then finished with the events of its window, or
# rejected / aborted. Published by the simulator to the bridge and by the bridge to the agent.
string STARTED="started"
string FINISHED="finished"
string REJECTED="rejected"
string ABORTED="aborted"

std_msgs/Header header           # stamp: when this state was reached (robot or simulated time)
string id                        # the bridge's id of the command
string command                   # a RobotCommand constant
string state                     # one of the constants above
builtin_interfaces/Time started  # when the command started (zero before it did)
bool hand_touch                  # a touch of the right hand during the action window
bool eye_gaze                    # mutual gaze during the action window
string detail                    # why it was rejected or aborted
string backend                   # sim | naoqi
string request                   # the id of the agent's command or episode request this answers
