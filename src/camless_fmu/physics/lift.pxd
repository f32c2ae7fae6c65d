# Compiled declarations of lift.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.params.views cimport LiftView

cdef class LiftProfile:
    cdef dict __dict__
    cdef public object p
    cdef public LiftView _p
    cdef public double deg_per_s, T

    @cython.locals(p=LiftView, theta=double, crank=double, phase=double, tau=double, T=double, u=double,
                   du=double, ddu=double, s=double, ds=double, dds=double, ddds=double, L=double)
    cpdef tuple evaluate(self, double t)
