"""The plugin life cycle, and an optional base class for it.

A plugin is a class with a ``name`` and ``@hookimpl`` methods (or, for a
stateless plugin, a module of ``@hookimpl`` functions).  Each run creates its
own instance, so an instance may hold per-run state:

1. **init**: ``Plugin(params)`` with its validated ``Params`` (a pydantic
   model, filled from the scenario's ``[params.NAME]`` table) when the class
   declares one, else ``Plugin()``.  Keep it cheap and free of side effects:
   it runs in every replicate process.
2. **run start**: ``ncs_run_start(learner, world, run_index, context)``, if
   implemented (any subset of the arguments), before the first trial;
   ``context`` is the run's :class:`~ncs_des.plugins.context.RunContext`.
3. the stage and observer hooks it implements, during the run;
4. **run end**: ``ncs_run_end(learner, world, run_index)``, if implemented.

:class:`Plugin` only stores ``params``; subclassing it is not required.

For type checkers :class:`Plugin` is generic in its parameters' model: a
plugin with parameters derives from ``Plugin[ItsParams]`` (and sets
``Params = ItsParams``), one without from ``Plugin[None]``, so that
``self.params.x`` is checked.  A base class that subclasses reuse with a
wider model stays generic (``class Base(Plugin[P])``, with ``P`` from here or
a type variable bound to its own model).
"""

from __future__ import annotations

from typing import Any, ClassVar, Generic, TypeVar, overload

from pydantic import BaseModel

#: a plugin's parameters: its ``Params`` model, or None for a plugin without
P = TypeVar("P", bound=BaseModel | None)


class Plugin(Generic[P]):
    """Base of the built-in plugins: ``self.params`` is the validated ``Params``
    (``None`` for a plugin without parameters)."""

    #: the name scenarios select it by (an entry point's name overrides it)
    name: ClassVar[str]
    #: the model of ``[params.NAME]``, or None for a plugin without parameters
    #: (the class that ``P`` stands for; a ClassVar cannot name a type variable)
    Params: ClassVar[type[BaseModel] | None] = None
    #: the validated ``[params.NAME]`` (None without ``Params``)
    params: P

    @overload
    def __init__(self: Plugin[None]) -> None: ...
    @overload
    def __init__(self, params: P) -> None: ...
    def __init__(self, params: Any = None) -> None:
        self.params = params
