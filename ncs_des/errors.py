"""Errors the command line reports in one line, without a traceback.

Each message names the file, the key and what was expected; the CLI prints
``ncs-des: error: <message>`` and exits with status 2.
"""


class NcsError(Exception):
    """Base of the errors that are the user's to fix (bad input, refused output)."""


class ScenarioError(NcsError):
    """A scenario file, an override or a map is not what the run needs."""


class OutputError(NcsError):
    """The output path exists (and ``--force`` was not given) or is unwritable."""


class HistoryError(NcsError):
    """A history file is missing, unreadable or not an ncs-des history."""
