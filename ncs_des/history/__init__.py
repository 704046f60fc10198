"""Run histories in HDF5: ``schema`` (names, dtypes, format version),
``segments`` (writing a running history as ``.npz`` segments in a partial
folder), ``assemble`` (reading that folder as one history, packing it into
HDF5), ``guarded`` (what a history must look like, read without a traceback)
and ``reader`` (opening a history and reading it back as numpy arrays).
``writer`` and ``layout`` are the old paths of ``segments`` and ``guarded``."""
