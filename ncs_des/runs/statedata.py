"""State as data: arrays and JSON values, never objects.

A world's :meth:`~ncs_des.kernel.world.World.save_state` and a plugin's
``ncs_checkpoint`` return a *data value*, one of:

* ``None``, ``bool``, ``int`` (any size), ``float`` (NaN and infinities too), ``str``;
* a ``list`` or ``tuple`` of data values (a tuple comes back as a list);
* a ``dict`` with ``str`` keys and data values (the key ``"$array"`` is reserved);
* a numpy array of booleans, integers, floats, complex numbers or strings
  (not ``object``), which comes back as an array of the same dtype and shape.

Numpy scalars other than ``float64`` (``np.int64(3)``, ``np.bool_``) are not
data: pass ``int(x)``, or a 0-d array.  Such a value is saved as JSON text
whose arrays are replaced by ``{"$array": "<name>"}`` references to arrays
stored beside it (:func:`pack`), and read back by :func:`unpack`, which builds
nothing but these types: no code runs, whatever the file holds.
"""

from __future__ import annotations

import json

import numpy as np

#: the key of an array reference in packed JSON
REF = "$array"
#: dtype kinds an array may have (bool, signed, unsigned, float, complex, unicode)
ARRAY_KINDS = "biufcU"


class NotData(ValueError):
    """A value is not a data value; the message names where (``at state['a'][0]: ...``)."""


def _where(path: str) -> str:
    return f"at {path}" if path else "at the top"


def pack(value, prefix: str, arrays: dict, path: str = "") -> object:
    """``value`` as a JSON-able tree; each array goes into ``arrays`` under
    ``prefix + str(n)`` and is replaced by a reference.  Raises :class:`NotData`."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int) and not isinstance(value, np.generic):
        return int(value)
    if isinstance(value, float) and (not isinstance(value, np.generic) or isinstance(value, np.float64)):
        return float(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in ARRAY_KINDS or value.dtype.hasobject:
            raise NotData(f"{_where(path)}: an array of dtype {value.dtype} (arrays must hold "
                          "numbers, booleans or strings)")
        name = f"{prefix}{len(arrays)}"
        arrays[name] = value
        return {REF: name}
    if isinstance(value, (list, tuple)):
        return [pack(v, prefix, arrays, f"{path}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise NotData(f"{_where(path)}: the key {k!r} is a {type(k).__name__}, not a str")
            if k == REF:
                raise NotData(f"{_where(path)}: the key {REF!r} is reserved")
            out[k] = pack(v, prefix, arrays, f"{path}[{k!r}]")
        return out
    raise NotData(f"{_where(path)}: a {type(value).__module__}.{type(value).__qualname__}, not arrays or JSON values")


def dumps(tree) -> str:
    """A packed tree as JSON text (NaN and infinities as JSON's usual extension)."""
    return json.dumps(tree)


def unpack(tree, arrays: dict, path: str = ""):
    """The data value of a packed ``tree`` (parsed JSON), its references taken
    from ``arrays``.  Raises :class:`NotData` for a reference to an array that
    is not there, or a malformed reference."""
    if isinstance(tree, list):
        return [unpack(v, arrays, f"{path}[{k}]") for k, v in enumerate(tree)]
    if isinstance(tree, dict):
        if REF in tree:
            name = tree[REF]
            if len(tree) != 1 or not isinstance(name, str) or name not in arrays:
                raise NotData(f"{_where(path)}: a reference {tree!r} to no saved array")
            return arrays[name]
        return {k: unpack(v, arrays, f"{path}[{k!r}]") for k, v in tree.items()}
    return tree


def loads(text: str):
    """Parse JSON text (only JSON: no object hooks)."""
    return json.loads(text)


def same(a, b) -> bool:
    """Whether two data values are equal: the same tree, the same arrays (dtype,
    shape and bits: NaN equals NaN) and the same numbers (by their bits)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes())  # fmt: skip
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return type(a) is type(b) and a == b
