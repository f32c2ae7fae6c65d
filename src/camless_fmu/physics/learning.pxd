# Compiled declarations of learning.py (see camless_fmu/_compiled.py).
cimport cython

cdef class LandingTarget:
    cdef public double margin, height, step

cdef class CycleLearning:
    cdef public double Ts, gain, a, keep, limit, lift, g, g0, rate, charge, charge_lift, u_seen
    cdef public long lead, delay, peak, events, n, tail, n0, cursor
    cdef public bint active, rising
    cdef public list u, X, e_now, u_now, x_now
    cdef public LandingTarget landing

    @cython.locals(in_flight=bint, e=double, u=double, c=double)
    cpdef double sample(self, bint rest, bint seated, double x_ref, double v_ref, double x_v, long delay=*)

    @cython.locals(T=LandingTarget, M=double, x=double)
    cpdef double target(self, bint rest, double x_ref, double v_ref)

    @cython.locals(u=double)
    cpdef double step(self, bint rest, double x_ref, double v_ref, double error, bint apply)

    @cython.locals(X=list, n=long, N=long, g=double, i=long)
    cpdef double _progress(self, double x, double v)

    @cython.locals(u=list, N=long, i=long)
    cpdef double _correction(self, double g)
