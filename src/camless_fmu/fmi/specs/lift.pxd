# Compiled declarations of lift.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.lift cimport LiftProfile

cdef class _LiftCore:
    cdef dict __dict__
    cdef public LiftProfile profile
    cdef public tuple values
    cdef public double t

cpdef list _lift_read(_LiftCore c)

cpdef list _lift_step(_LiftCore c, list u, double t, double h)
