"""The SocialDQN topic contract in code: topic names, QoS, the records the messages carry and
their validation, the record <-> message mapping, the bag definitions and the node runtime.

``msg_defs/README.md`` is the human-readable contract and ``msg_defs/socialdqn_msgs`` the message
types; this package is what the nodes import so the names and record fields cannot drift between
them. Only ``runtime`` and ``qos`` use rclpy.
"""
