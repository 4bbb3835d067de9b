# agent -> pepper_bridge: begin an episode (the simulator spawns a new human; the robot rests).
string request                   # unique per request (<agent>:<episode>), echoed by the reset's statuses
uint32 episode
string reason                    # why, for the log: start, terminated, truncated, stale input, ...
string agent                     # the sending agent instance
