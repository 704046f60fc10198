"""The robot arena of paper sections 7-9: ``physics`` (the pymunk space, the
sensors, the actions' wheel speeds), ``events`` (the default physics: motion
in closed form, contacts predicted by ``contacts``), ``stepped`` (the
reference: pymunk stepped), ``world`` (the phototaxis task as a timed world),
``scripted`` (the hand-written controller and the optimum it gives),
``config`` (its keys)."""

from .config import ArenaConfig, SetBox, SetLit, SwapInputs
from .events import EventArena
from .physics import ACTION_NAMES, BOX, BUMPERS, FORWARD, LEFT, RIGHT, Arena
from .scripted import ScriptedAgent, scripted_action
from .stepped import SteppedArena
from .world import EventWorld, PhototaxisWorld, SteppedWorld, optimal_time

__all__ = [
    "ACTION_NAMES", "BOX", "BUMPERS", "FORWARD", "LEFT", "RIGHT", "Arena", "ArenaConfig", "EventArena", "EventWorld",
    "PhototaxisWorld", "ScriptedAgent", "SetBox", "SetLit", "SteppedArena", "SteppedWorld", "SwapInputs",
    "optimal_time", "scripted_action",
]
