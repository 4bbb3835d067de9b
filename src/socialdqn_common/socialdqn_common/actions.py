"""The four social actions, in the Q-network's output order (index = action id everywhere)."""

from __future__ import annotations

ACTIONS = ("wait", "look", "wave", "handshake")
