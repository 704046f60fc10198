"""Constructivism stages.

``none``: rules keep the hidden nodes they were born with (Figs 2, 3 and 6).
"""

from __future__ import annotations

from .hookspecs import hookimpl


class NoConstructivism:
    """Constructivism ``none``: the hidden layer never changes."""

    name = "none"

    @hookimpl
    def ncs_construct(self, learner, batch):
        return None
