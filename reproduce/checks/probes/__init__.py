"""Case families of reproduce/checks/bad_input_probe.py, one module each (see ``probe_modules`` there)."""
