"""The discrete-event kernel: SimPy processes that drive an agent against a world.

``events`` is the vocabulary (:class:`Cause`, :class:`Outcome`,
:class:`StepContext`); ``trial`` is the one trial loop every world runs
through, with one sub-generator per way of performing an action;
``simulation`` builds the SimPy environment for one run.  Only the
vocabulary is imported here (worlds use it; the loop imports the worlds).
"""

from .events import Cause, Outcome, StepContext

__all__ = ["Cause", "Outcome", "StepContext"]
