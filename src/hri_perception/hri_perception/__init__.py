"""Per-frame face, emotion and gaze signals for the SocialDQN agent, on ROS4HRI (REP-155) topics."""
