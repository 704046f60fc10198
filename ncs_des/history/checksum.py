"""A checksum on every dataset of a packed history, and the check a reader makes of it.

In ``OUT.h5`` every dataset that can be chunked carries HDF5's Fletcher-32
filter: the library checks it whenever a chunk is read, and a read of a
damaged chunk fails (the readers report "data fails its checksum").  The
datasets that cannot carry a filter -- scalars (``/scenario``,
``/scenario_resolved``), variable-length strings, empty arrays -- carry an
attribute :data:`ATTRIBUTE` instead: the SHA-256, in hex, of
:func:`digest`'s canonical bytes of the dataset's value (its shape, then its
elements: numbers and fixed-length strings as little-endian bytes, each text
of a string dataset as its UTF-8 bytes, length first).

:func:`checked` is what a reader calls on the value it read: it compares
the value with the attribute and raises a one-line
:class:`~ncs_des.errors.HistoryError` naming the file and the dataset when
they differ.  A dataset with neither (a history packed before the
attribute existed, or a partial folder read in memory) is not checked.
"""

from __future__ import annotations

import hashlib

import h5py
import numpy as np

from ..errors import HistoryError

#: the attribute holding the SHA-256 (hex) of a dataset that carries no Fletcher-32 filter
ATTRIBUTE = "sha256"


def digest(value) -> str:
    """The SHA-256 (hex) of ``value`` (what ``ds[()]`` returns) in canonical bytes (see the module)."""
    h = hashlib.sha256()
    if isinstance(value, (bytes, str)):
        value = np.array([value], dtype=object).reshape(())
    a = np.asarray(value)
    h.update(repr(tuple(a.shape)).encode())
    if a.dtype.kind in "OU":  # variable-length strings (h5py gives bytes or str)
        for item in a.ravel():
            data = item.encode("utf-8") if isinstance(item, str) else bytes(item)
            h.update(len(data).to_bytes(8, "little"))
            h.update(data)
    else:
        h.update(np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes())
    return h.hexdigest()


def needs_attribute(ds: h5py.Dataset) -> bool:
    """Whether ``ds`` carries no Fletcher-32 filter (so it needs :data:`ATTRIBUTE`)."""
    return not ds.fletcher32


def seal(ds: h5py.Dataset) -> None:
    """Give ``ds``, if it has no Fletcher-32 filter, its :data:`ATTRIBUTE` (from its value as written)."""
    if needs_attribute(ds):
        ds.attrs[ATTRIBUTE] = digest(ds[()])


def checked(ds: h5py.Dataset, value, name: str | None = None):
    """``value`` (just read from ``ds``), after checking it against ``ds``'s :data:`ATTRIBUTE`
    if it has one; else a :class:`HistoryError`: ``NAME: /scenario: data fails its checksum
    (the file is damaged)`` (``name``: how to name the file; default its file name)."""
    expected = ds.attrs.get(ATTRIBUTE) if ATTRIBUTE in ds.attrs else None
    if expected is None:
        return value
    if isinstance(expected, bytes):
        expected = expected.decode("ascii", "replace")
    if not isinstance(expected, str) or digest(value) != expected:
        raise HistoryError(f"{name or ds.file.filename}: {ds.name}: data fails its checksum (the file is damaged)")
    return value


def verify_file(f: h5py.File, name: str | None = None) -> int:
    """Check every dataset of ``f`` that carries :data:`ATTRIBUTE` (reading it whole);
    return how many were checked.  Chunked datasets are checked by HDF5 as they are read."""
    found = []
    f.visititems(lambda _, obj: found.append(obj) if isinstance(obj, h5py.Dataset) and ATTRIBUTE in obj.attrs else None)
    for ds in found:
        checked(ds, ds[()], name)
    return len(found)


__all__ = ["ATTRIBUTE", "checked", "digest", "needs_attribute", "seal", "verify_file"]
