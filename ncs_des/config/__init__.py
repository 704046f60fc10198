"""Configuration: the scenario model and how it is read.

``ncs_des.strict`` holds what every configuration model is built from
(``base``, ``limits`` and ``files`` here are its old paths), ``scenario``
composes the scenario from its owners' models (each world kind's ``Config``,
its change models, each plugin's ``Params``), ``loading`` reads a file with
its ``--set`` overrides, ``overrides`` and ``messages`` parse ``--set`` and
word errors.  (Nothing is imported here: worlds and plugins import ``ncs_des.strict``.)
"""
