"""SocialDQN: the Q-network, replay, DQN learner and the ``socialdqn`` train/evaluate/report command."""
