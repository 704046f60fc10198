"""The version of ncs-des (one place: the package metadata reads it here)."""

__version__ = "0.2.0"
