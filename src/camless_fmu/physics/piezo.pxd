# Compiled declarations of piezo.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.linear cimport AffineFlow
from camless_fmu.physics.params.views cimport PiezoView

cdef class PreisachOperator:
    cdef dict __dict__

cdef class PiezoElectrical:
    cdef dict __dict__
    cdef public object p, preisach, _flows, _w_region, _flow_rc
    cdef public PiezoView _p
    cdef public double V_a, V_z, F_prev, V_in, _R0_Cz
    cdef public long switches

    @cython.locals(V_h=double, dVa=double)
    cpdef int _region(self, double V_a, double V_z, double V_in)

    @cython.locals(p=PiezoView, V_h=double, V_a=double, remaining=double, r=int, r_end=int,
                   flow=AffineFlow, bound=double, t_c=double, x=tuple, x_end=tuple, w=tuple)
    cpdef step(self, double V_in, double F_z, double h)
