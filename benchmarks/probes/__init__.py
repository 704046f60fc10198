"""Case families of benchmarks/bad_input_probe.py, one module each (see ``probe_modules`` there)."""
