# One SocialDQN state, by reference: the 8 camera images it was built from (by header stamp on
# Transition.camera_topic), their per-frame face labels, and the majority emotion class.
builtin_interfaces/Time[] stamps
string[] labels
uint8 emotion
