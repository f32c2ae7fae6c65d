# Compiled declarations of controllers.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.sampling cimport Sampled

cdef class _CtrlCore:
    cdef dict __dict__
    cdef public Sampled ctrl
    cdef public double t0
    cdef public long n

@cython.locals(k=Sampled)
cpdef list _ctrl_read(_CtrlCore c)

@cython.locals(k=Sampled, Ts=double, end=double)
cpdef list _ctrl_step(_CtrlCore c, list u, double t, double h)
