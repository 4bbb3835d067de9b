"""Per-frame face, emotion and gaze signals for the SocialDQN agent (ROS4HRI topics).

The node arrives with the node-graph issue; the emotion grouping it will use is
``sim_human.emotions``.
"""
