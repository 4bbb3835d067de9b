"""Robot backends behind :class:`pepper_bridge.core.Backend`: ``sim`` (this package) and ``naoqi``."""
