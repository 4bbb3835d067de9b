"""The SocialDQN topic contract in code: topic names, JSON wire records, bag message definitions.

``msg_defs/README.md`` is the human-readable contract; this package is what the nodes import so
the names and record fields cannot drift between them. Pure Python, no rclpy.
"""
