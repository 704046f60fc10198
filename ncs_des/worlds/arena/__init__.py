"""The robot arena of paper sections 7-9: ``physics`` (pymunk, sensors,
reflexes), ``world`` (the phototaxis task as a timed world), ``scripted`` (the
hand-written controller and the optimum it gives), ``config`` (its keys)."""

from .config import ArenaConfig, SetBox, SetLit, SwapInputs
from .physics import ACTION_NAMES, BOX, BUMPERS, FORWARD, LEFT, RIGHT, Arena
from .scripted import ScriptedAgent, scripted_action
from .world import PhototaxisWorld, optimal_time

__all__ = [
    "ACTION_NAMES", "BOX", "BUMPERS", "FORWARD", "LEFT", "RIGHT", "Arena", "ArenaConfig", "PhototaxisWorld",
    "ScriptedAgent", "SetBox", "SetLit", "SwapInputs", "optimal_time", "scripted_action",
]
