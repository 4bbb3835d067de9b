"""Maps SocialDQN actions to a robot backend: the simulated human (``sim``) or NAOqi (``naoqi``).

The node and its backends arrive with the node-graph and robot issues.
"""
