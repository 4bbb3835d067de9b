"""SocialDQN's recorded data: the recorder node, rosbag2-compatible MCAP bags, and the offline
dataset rebuilt from them. No simulator, no torch: what a robot laptop records with."""
