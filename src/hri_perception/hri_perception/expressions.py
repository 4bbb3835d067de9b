"""REP-155 Expression constants and their mapping to the emotion labels the agent groups.

The simulator speaks Ekman names (``socialdqn_common.emotions``); ROS4HRI speaks Expression constants.
The agent turns a frame's expression back into a label that ``majority_class`` understands.
"""

from __future__ import annotations

from socialdqn_common.emotions import NO_FACE

EXPRESSIONS = ("neutral", "happy", "sad", "angry", "surprised", "disgusted", "scared")

EKMAN_TO_EXPRESSION = {
    "neutral": "neutral", "unknown": "neutral", "contempt": "neutral",
    "enjoyment": "happy", "happiness": "happy", "surprise": "surprised",
    "sadness": "sad", "anger": "angry", "disgust": "disgusted", "fear": "scared",
}
EXPRESSION_TO_LABEL = {
    "neutral": "neutral", "happy": "happiness", "surprised": "surprise", "sad": "sadness",
    "angry": "anger", "disgusted": "disgust", "scared": "fear",
}


class UnknownExpression(ValueError):
    """An expression that is not a REP-155 constant this project knows."""


def expression_for(label: str) -> str:
    """Ekman/detector label -> Expression constant ("" for no face)."""
    if label == NO_FACE:
        return ""
    try:
        return EKMAN_TO_EXPRESSION[label]
    except KeyError:
        raise UnknownExpression(f"no REP-155 expression for label {label!r}") from None


def label_for(expression: str) -> str:
    """Expression constant ("" = no face) -> the label ``majority_class`` groups."""
    if not expression:
        return NO_FACE
    try:
        return EXPRESSION_TO_LABEL[expression]
    except KeyError:
        raise UnknownExpression(f"unknown expression {expression!r}; expected one of {EXPRESSIONS}") from None
