# Compiled declarations of hydraulic.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.linear cimport AffineFlow
from camless_fmu.physics.params.views cimport HydraulicView

cdef class HydraulicPlant:
    cdef dict __dict__
    cdef public object p, _decay, _peak
    cdef public HydraulicView _p
    cdef public AffineFlow free
    cdef public double A_e, K_q, K_ff, x_sk, F_ext, x_v, v, pressure, v_seat, F_gas_applied
    cdef public bint seated, gas_armed
    cdef public long landings

    @cython.locals(p=HydraulicView)
    cpdef double gas_force(self, double x_v)

    @cython.locals(p=HydraulicView)
    cpdef tuple _w_free(self, double Q, double F)

    @cython.locals(p=HydraulicView, Q=double, remaining=double, pr=double)
    cpdef step(self, double x_sk, double F_ext, double h)

    @cython.locals(p=HydraulicView, F_gas0=double, p_inf=double, p_lift=double, p0=double, p_end=double,
                   ratio=double, t_c=double)
    cpdef double _step_seated(self, double Q, double F_ext, double dt, double h)

    @cython.locals(x_mid=double, F_gas=double, t_c=double, x0=tuple, x1=tuple, w=tuple)
    cpdef double _step_free(self, double Q, double F_ext, double dt, double h)
