# Compiled declarations of timing.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.linear cimport AffineFlow
from camless_fmu.physics.params.views cimport ModelView

cdef class LoopTiming:
    cdef dict __dict__
    cdef public double Ts, lead_ref
    cdef public int n_p, n_v

    cpdef int _extra(self, double t, double stamp)

    @cython.locals(lead=double)
    cpdef update(self, double t, double t_ref, double t_x_sk, double t_x_v)

cpdef tuple advance_reference(double x, double v, double a, double j, double tau)

cdef class InnerPredictor:
    cdef dict __dict__
    cdef public AffineFlow flow
    cdef public double gain, Ts

    @cython.locals(i=int, out=list)
    cpdef list predict(self, double x, double v, y_newest_first, int n)

cdef class OuterPredictor:
    cdef dict __dict__
    cdef public object m
    cdef public ModelView _m
    cdef public double Ts, A_e

    @cython.locals(m=ModelView, h=double, g=double, Q=double, da=double, x_sk=double)
    cpdef tuple predict(self, double x, double v, double a, double F, x_sk_seq, double d=*)
