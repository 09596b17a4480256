"""herd from Python: Gymnasium environments, a threaded vector env and demo files.

``import herd`` registers the environments with Gymnasium::

    import gymnasium, herd
    env = gymnasium.make("herd/PickAndPlace-v0")

(or ``gymnasium.make("herd:herd/PickAndPlace-v0")`` without the import). The arm tasks
follow Gymnasium-Robotics' goal-env contract; see docs/python.md in the repository.
"""

from . import demos
from ._herd import HerdError, bundled_urdf
from .envs import ENV_IDS, HerdEnv, HerdGoalEnv, _register
from .vector import HerdVectorEnv

__all__ = [
    "ENV_IDS",
    "HerdEnv",
    "HerdError",
    "HerdGoalEnv",
    "HerdVectorEnv",
    "bundled_urdf",
    "demos",
]

_register()
