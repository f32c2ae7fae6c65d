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

cdef class InnerPredictor:
    cdef dict __dict__
    cdef public AffineFlow flow
    cdef public double gain, Ts

cdef class OuterPredictor:
    cdef dict __dict__
    cdef public object m
    cdef public ModelView _m
    cdef public double Ts, A_e
