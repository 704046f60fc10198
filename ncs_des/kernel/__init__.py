"""The discrete-event kernel: SimPy processes and the event vocabulary."""

from .events import Outcome, StepContext
from .simulation import simulate

__all__ = ["Outcome", "StepContext", "simulate"]
