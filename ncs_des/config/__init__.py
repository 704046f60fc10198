"""Configuration: the scenario model and how it is read.

``base`` holds what every configuration model is built from, ``scenario``
composes the scenario from its owners' models (each world kind's ``Config``,
its change models, each plugin's ``Params``), ``loading`` reads a file with
its ``--set`` overrides, ``overrides`` and ``messages`` parse ``--set`` and
word errors.  (Nothing is imported here: worlds and plugins import ``base``.)
"""
