# Compiled declarations of spec.py (see camless_fmu/_compiled.py).

cdef class StampedCore:
    cdef public object core
    cdef public double stamp
