"""World kind ``robot``: a T-NCS scenario over the robot link (docs/robot.md).
``config`` (its keys: the arena's and the link's), ``world`` (the learner's side
of the link)."""

from .config import LINK_KEYS, RobotConfig
from .world import RobotWorld

__all__ = ["LINK_KEYS", "RobotConfig", "RobotWorld"]
