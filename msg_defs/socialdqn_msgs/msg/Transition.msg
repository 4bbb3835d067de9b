# One step of experience as the DQN trainer stores it, written by the recorder for every step the
# agent node completes. Frames are never copied: state and next_state reference camera images.
string run                       # the agent instance; episode numbers restart with it
uint32 episode
uint32 step                      # 1-based step within the episode
string camera_topic
string[] emotion_classes         # index names for StateRef.emotion, e.g. no_face,neutral,positive,negative
StateRef state
string action                    # wait | look | wave | handshake
uint8 action_index
float32[] q_values               # empty when the agent did not run the network (stale input)
float32 epsilon
bool explored                    # the action was drawn at random (epsilon-greedy)
string fallback                  # why the agent overrode the network ("" = it did not)
string action_id                 # the bridge's id of the action, as on /pepper/action_status
builtin_interfaces/Time action_started
builtin_interfaces/Time action_finished
bool hand_touch                  # a touch during the action window
bool eye_gaze                    # mutual attention during the action window
float32 action_reward
float32 timeout_penalty
float32 reward                   # action_reward + timeout_penalty, what the learner stores
bool terminated                  # successful handshake: no bootstrap
bool truncated                   # time-out: bootstrap from next_state
StateRef next_state
