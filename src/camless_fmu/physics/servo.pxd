# Compiled declarations of servo.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.linear cimport AffineFlow
from camless_fmu.physics.params.views cimport ServoView

cdef class ServoValve:
    cdef dict __dict__
    cdef public object p
    cdef public ServoView _p
    cdef public AffineFlow flow
    cdef public double x, v, dx_p, F_sk

    @cython.locals(p=ServoView)
    cpdef step(self, double dx_p, double F_sk, double h)
