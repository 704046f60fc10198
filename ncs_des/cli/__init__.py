"""The ``ncs-des`` command line (``main``): one-line errors, status 2 for bad input."""

from .main import main

__all__ = ["main"]
