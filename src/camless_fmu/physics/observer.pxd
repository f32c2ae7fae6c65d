# Compiled declarations of observer.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.params.views cimport ModelView

cdef class FlowDisturbanceObserver:
    cdef dict __dict__
    cdef public object m, omega, _gains, _Phi, _Gamma, _L, _flat
    cdef public ModelView _m
    cdef public double Ts, d_max, A_e, _seat_decay, v, p, d, r, L1, L2, L3
    cdef public long order

    @cython.locals(m=ModelView, Ts=double, v=double, p=double, d=double, v1=double, p1=double, innov=double)
    cpdef double update(self, double Q_m, double v_meas, double F_m, bint seated)

    @cython.locals(m=ModelView, g=double, v=double, p=double, d=double, r=double, v1=double, p1=double,
                   d1=double, r1=double, innov=double,
                   P00=double, P01=double, P02=double, P03=double, P10=double, P11=double, P12=double,
                   P13=double, P20=double, P21=double, P22=double, P23=double, P30=double, P31=double,
                   P32=double, P33=double, G00=double, G01=double, G10=double, G11=double, G20=double,
                   G21=double, G30=double, G31=double, L0=double, L1=double, L2=double, L3=double)
    cpdef double _update_sampled(self, double Q_m, double v_meas, double F_m, bint seated)
