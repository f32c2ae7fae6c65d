# Compiled declarations of phases.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.params.views cimport ControllerParamsView

cdef class LawGains:
    cdef public double a_m, b_m, c_m, d_m, lam2, lam_2, kappa_o, eta_o, eta_i, eta_h, kappa_i, gb_i
    cdef public double neg_c_n, neg_W, half_hold, neg_hold, hold_rate, Q_hold, two_band, W_half, A_e, ramp_learn
    cdef public long settle_after, settle_learn
    cdef public bint learn_hold

cdef class Additions:
    cdef public bint position_surface, inner_integral, branch_from_play, disturbance_observer, charge
    cdef public bint load_capture, load_model, hold, set_down, delay_compensation, gas_feedforward, pressure_observer, learning
    cdef public bint ff_reference

cdef class SampleData:
    cdef public bint rest
    cdef public double x_meas, x_ref_host, j_ref, x_ref, v_ref, a_ref, x_v, v_v, a_v, x_p, v_p, F_gas, dF_gas

cdef class HoldPhase:
    cpdef bint active(self, object c, SampleData s)
    @cython.locals(n=long, learn=bint, long_loop=bint)
    cpdef tuple flow(self, object c, SampleData s)

cdef class SetDownPhase:
    cpdef bint active(self, object c, SampleData s)
    @cython.locals(p=ControllerParamsView, e_x=double, e_v=double, e_a=double, Q=double, s_o=double, Q_ff=double)
    cpdef tuple flow(self, object c, SampleData s)

cdef class EventPhase:
    cpdef bint active(self, object c, SampleData s)
    @cython.locals(p=ControllerParamsView, Q=double, s_o=double, Q_ff=double)
    cpdef tuple flow(self, object c, SampleData s)

cdef class ChargePhase(EventPhase):
    cpdef bint active(self, object c, SampleData s)
    @cython.locals(Q=double, s_o=double, Q_ff=double)
    cpdef tuple flow(self, object c, SampleData s)
