"""Run histories in HDF5: ``schema`` (names, dtypes, format version),
``writer`` (the recorder observer, crash-safe appends, packing) and
``reader`` (opening a history and reading it back as numpy arrays)."""
