"""Figures of histories as PNG files: ``figures`` (the paper's curves, and
several histories compared on one axes) and ``arena`` (a top-down picture of
the robot arena with a logged trial's path)."""
