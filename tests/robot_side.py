"""Runs one node's ``main`` in a process where the training-side packages cannot be imported, as on
a robot install (used by test_robot_install.py): ``python robot_side.py MODULE [ARGS...]``."""

from __future__ import annotations

import importlib
import importlib.abc
import sys

# what a robot install (agent, bridge, perception, recorder) must not need
TRAINING_SIDE = ("sim_human", "gymnasium", "flask", "matplotlib", "ray", "rliable", "arch", "pandas")


class RefuseTrainingSide(importlib.abc.MetaPathFinder):
    def find_spec(self, name: str, path=None, target=None):  # noqa: ANN001 - the MetaPathFinder signature
        if name.split(".")[0] in TRAINING_SIDE:
            raise ModuleNotFoundError(f"No module named {name!r} (not part of a robot install)", name=name)
        return None


if __name__ == "__main__":
    sys.meta_path.insert(0, RefuseTrainingSide())
    module = importlib.import_module(sys.argv[1])
    sys.exit(module.main(sys.argv[2:]))
