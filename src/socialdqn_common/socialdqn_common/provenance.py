"""Names for where recorded frames came from, shared by the bag reader that finds them and the
agent that reports what its network learned from."""

SIMULATOR, UNKNOWN = "simulator", "unknown"  # a bag's world: with the simulator's ground truth, or without
UNRECORDED = "unrecorded"  # a simulator's frame whose ground truth predates camera_style and face_labels
INVALID = "invalid"  # a ground truth message the record refuses (say, a labelling rule this code does not know)
