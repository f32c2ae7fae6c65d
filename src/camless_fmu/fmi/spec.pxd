# Compiled declarations of spec.py (see camless_fmu/_compiled.py).
