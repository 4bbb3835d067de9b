"""Maps SocialDQN actions to a robot backend (``sim`` here; ``naoqi`` on the real Pepper)."""
