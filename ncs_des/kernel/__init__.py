"""The discrete-event kernel: SimPy processes that drive an agent against a world.

``outcomes`` (formerly ``events``) is the vocabulary (:class:`Cause`, :class:`Outcome`,
:class:`StepContext`); ``trial`` is the one trial loop every world runs
through, with one sub-generator per way of performing an action;
``simulation`` builds the SimPy environment for one run; ``world`` is the
interface the loop drives (:class:`World`, :class:`TimedWorld`) and
``changes`` the scenario changes and their schedule.  The kernel imports no
world kind and no learner (docs/architecture.md).  Only the vocabulary is
imported here.
"""

from .outcomes import Cause, Outcome, StepContext

__all__ = ["Cause", "Outcome", "StepContext"]
