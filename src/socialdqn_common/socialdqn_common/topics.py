"""Default topic names (each node can remap them with ``--ros-args -r`` or its params file)."""

from __future__ import annotations

CLOCK = "/clock"
CAMERA = "/camera/front/image_raw"  # naoqi_driver2's name for the top camera
SIM_GROUND_TRUTH = "/sim/ground_truth"
SIM_COMMAND = "/sim/robot/command"
SIM_STATUS = "/sim/robot/status"
HAND_TOUCH = "/pepper/right_hand_touched"  # REP-155 has none; never /hand_touch (naoqi_bridge_msgs)
ACTION_STATUS = "/pepper/action_status"
EMERGENCY_STOP = "/pepper/emergency_stop"  # std_srvs/Trigger: stop motion, arms to rest, refuse actions
RESUME = "/pepper/resume"  # std_srvs/Trigger: accept actions again after an emergency stop
LOOKING_AT_ROBOT = "/pepper/looking_at_robot"  # Bool from ALGazeAnalysis (naoqi backend)
NAOQI_EXPRESSION = "/pepper/face_expression"  # JSON NaoqiExpression from ALFaceCharacteristics (naoqi backend)
FACES_TRACKED = "/humans/faces/tracked"
GAZING = "/humans/interactions/gazing"
FRAME_SIGNALS = "/hri_perception/frame_signals"
ACTION = "/socialdqn/action"
EPISODE = "/socialdqn/episode"
Q_VALUES = "/socialdqn/q_values"
STEP = "/socialdqn/step"
TRANSITIONS = "/socialdqn/transitions"  # bag only: written by the recorder, never published


def face_topic(face_id: str, leaf: str) -> str:
    """REP-155 per-face topic, e.g. ``/humans/faces/f1a2b3/expression``."""
    return f"/humans/faces/{face_id}/{leaf}"


def person_topic(person_id: str, leaf: str) -> str:
    return f"/humans/persons/{person_id}/{leaf}"
