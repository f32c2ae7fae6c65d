# Compiled declarations of timing.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.linear cimport AffineFlow
from camless_fmu.physics.params.views cimport ModelView

cdef class InnerPredictor:
    cdef dict __dict__
    cdef public AffineFlow flow
    cdef public double gain, Ts, omega2

    cpdef tuple step(self, double x, double v, double y)

    @cython.locals(i=int, out=list)
    cpdef list predict(self, double x, double v, y_newest_first, int n)

cdef class LoopTiming:
    cdef dict __dict__
    cdef public double Ts, lead_ref, reference_lead, n_v
    cdef public int n_p
    cdef public bint identify_delay
    cdef public InnerPredictor model
    cdef public list J, parallel
    cdef public object prev

    @cython.locals(x0=double, v0=double, w2=double, J=list, mu=double, d=int, best=int, xd=double, vd=double)
    cpdef update(self, double x_p, double v_p, y_hist)

    @cython.locals(par=list)
    cpdef commit(self, double y, double x_start)

    @cython.locals(par=list, n=int, x0=double, v0=double, j=int)
    cpdef list piezo_path(self, double x_p, double v_p)

cpdef tuple advance_reference(double x, double v, double a, double j, double tau)

cdef class OuterPredictor:
    cdef dict __dict__
    cdef public object m
    cdef public ModelView _m
    cdef public double Ts, A_e

    @cython.locals(m=ModelView, h=double, g=double, Q=double, da=double, total=int, last=int, i=int, j=int)
    cpdef tuple predict(self, double x, double v, double a, double F, x_sk_seq, double d=*, double n=*)
