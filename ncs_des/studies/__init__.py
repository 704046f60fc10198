"""Studies: a base scenario, settings varied over a grid, replicates of each point (``ncs-des sweep``)."""

from .study import Point, Study, load_study
from .sweep import sweep

__all__ = ["Point", "Study", "load_study", "sweep"]
